"""Property-based fuzzing of scenario input (issue 13): mutate a valid, cheap beam
scenario - drop keys, swap types, insert NaN/inf, strings, lists, unknown keys,
shift values out of range, garble the file's bytes - and require that the
loader and ``vbi run`` either succeed or fail with one ScenarioError line (exit
2): never a traceback, never an internal error, never NaN in the JSON.

The example budget is bounded (deterministic examples, no database) so the
default test run stays short; ``HYPOTHESIS_FUZZ_EXAMPLES=2000`` raises it and
draws random examples (``--hypothesis-seed=N`` to repeat a run).
"""
from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import tomllib

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings, strategies as st

import vbi_env
from vbi_env.cli import main
from vbi_env.errors import ScenarioError

from .test_validation import CASE

BASE = tomllib.loads(CASE)
SCALE = int(os.environ.get("HYPOTHESIS_FUZZ_EXAMPLES", "0")) or None
FUZZ = settings(deadline=None, derandomize=SCALE is None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _paths(node, prefix=()):
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        yield prefix + (key,)
        if isinstance(value, (dict, list)):
            yield from _paths(value, prefix + (key,))


def _get(node, path):
    for key in path:
        node = node[key]
    return node


PATHS = list(_paths(BASE))
NUMBER_PATHS = [p for p in PATHS if isinstance(_get(BASE, p), (int, float)) and not isinstance(_get(BASE, p), bool)]
TABLE_PATHS = [()] + [p for p in PATHS if isinstance(_get(BASE, p), dict)]
ODD_VALUES = st.sampled_from([math.nan, math.inf, -math.inf, -1, 0, 0.5, -0.5, 3, 2.5, 1e12, -1e12, True, False,
                              "x", "", "nan", "true", [], [1.0], [1.0, math.nan], ["a"], {}, {"a": 1}])
FACTORS = st.sampled_from([-1.0, 0.0, 1e-3, 1e3, 1e9])
NEW_KEYS = st.sampled_from(["colour", "n_modes", "x", "EI", "file", "speed_mps", "model", "bumps"])

MUTATIONS = st.one_of(
    st.tuples(st.just("drop"), st.sampled_from(PATHS)),
    st.tuples(st.just("set"), st.sampled_from(PATHS), ODD_VALUES),
    st.tuples(st.just("scale"), st.sampled_from(NUMBER_PATHS), FACTORS),
    st.tuples(st.just("add"), st.sampled_from(TABLE_PATHS), NEW_KEYS, ODD_VALUES),
)
GARBLES = st.lists(st.tuples(st.integers(0, len(CASE.encode()) - 1), st.integers(0, 255)), min_size=1, max_size=4)


def mutated_text(mutation) -> bytes:
    raw = copy.deepcopy(BASE)
    kind, path = mutation[0], mutation[1]
    parent = _get(raw, path[:-1]) if kind != "add" else _get(raw, path)
    if kind == "drop":
        del parent[path[-1]]
    elif kind == "set":
        parent[path[-1]] = mutation[2]
    elif kind == "scale":
        parent[path[-1]] = parent[path[-1]] * mutation[2]
    else:
        parent[mutation[2]] = mutation[3]
    return tomli_w.dumps(raw).encode()


def garbled_text(garble) -> bytes:
    data = bytearray(CASE.encode())
    for position, byte in garble:
        data[position] = byte
    return bytes(data)


def check_load(path) -> None:
    try:
        vbi_env.load_scenario(path)
    except ScenarioError as exc:
        message = str(exc)
        assert message and "\n" not in message, repr(message)


def check_run(path) -> None:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(["run", str(path), "--json"])
        except SystemExit as stop:      # argparse; never expected here
            status = stop.code
    lines = err.getvalue().strip().splitlines()
    assert not any("Traceback" in line for line in lines), err.getvalue()
    assert status in (0, 2), err.getvalue()
    errors = [line for line in lines if line.startswith("vbi run: error: ")]
    assert all(line.startswith(("vbi run: error: ", "vbi run: warning: ")) for line in lines), lines
    if status == 2:
        assert len(errors) == 1, lines
        return
    assert not errors
    result = json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON output"))
    assert result["effects"]


@pytest.fixture(scope="module")
def scenario_path(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz") / "case.toml"


def test_the_unmutated_case_runs(scenario_path):
    scenario_path.write_text(CASE)
    check_run(scenario_path)


@settings(FUZZ, max_examples=SCALE or 300)
@given(mutation=MUTATIONS)
def test_mutated_scenarios_load_or_fail_in_one_line(scenario_path, mutation):
    scenario_path.write_bytes(mutated_text(mutation))
    check_load(scenario_path)


@settings(FUZZ, max_examples=SCALE or 150)
@given(garble=GARBLES)
def test_garbled_bytes_load_or_fail_in_one_line(scenario_path, garble):
    scenario_path.write_bytes(garbled_text(garble))
    check_load(scenario_path)


@settings(FUZZ, max_examples=SCALE or 40)
@given(change=st.one_of(MUTATIONS.map(mutated_text), GARBLES.map(garbled_text)))
def test_vbi_run_succeeds_or_exits_2_with_one_line(scenario_path, change):
    scenario_path.write_bytes(change)
    check_run(scenario_path)


# ------------------------------------------------ regressions of the CLI fuzz hunt
# Each case: (a change to the cheap CASE, the ``vbi`` arguments after the scenario path, the text the
# one-line message must name).  All must exit 2 with that one line, never a traceback or a silent run.

def _with(raw_change):
    def build(raw):
        raw_change(raw)
        return raw
    return build


def _vehicle(**keys):
    return _with(lambda raw: raw["vehicles"][0].update(keys))


def _search(**keys):
    return _with(lambda raw: raw.update(search=keys))


def _effect(**keys):
    return _with(lambda raw: raw["effects"][0].update(keys))


def _same(raw):
    return raw


BAD_INPUTS = {
    # speeds above any road vehicle: 1e9 km/h crossed the deck in one step (DAF null), a speed
    # profile at 1e9 km/h asked for a 3 TiB grid (MemoryError)
    "speed_kmh above 1000 km/h": (_vehicle(speed_kmh=1e9), [], "vehicles.0.speed_kmh"),
    "speed_mps above 1000 km/h": (_with(lambda r: (r["vehicles"][0].pop("speed_kmh"),
                                                   r["vehicles"][0].update(speed_mps=1e3))), [],
                                  "vehicles.0.speed_mps"),
    "speed_profile above 1000 km/h": (_vehicle(speed_profile=[[0.0, 60.0], [10.0, 1e9]]), [],
                                      "vehicles.0.speed_profile"),
    # effects where the static influence is identically zero (DAF undefined, daf_max null)
    "deflection on a beam support": (_effect(x=0.0), [], "effects.0.x"),
    "moment at a pinned end": (_effect(kind="moment", x=20.0), [], "effects.0.x"),
    "deflection on an interior support": (_with(lambda r: (r["bridge"].update(spans=[8.0, 12.0]),
                                                           r["effects"][0].update(x=8.0))), [], "effects.0.x"),
    # beam and ISO road sizes that exhausted the memory (OOM kill) instead of an error
    "beam with 6000 elements": (_with(lambda r: r["bridge"].update(spans=[5.0] * 3, elements_per_span=2000)), [],
                                "bridge.elements_per_span"),
    "beam with 100 spans": (_with(lambda r: r["bridge"].update(spans=[1.0] * 100)), [], "bridge.spans"),
    "iso road with 1e9 waves": (_with(lambda r: r["road"].update(profile="iso8608", **{"class": "B"},
                                                                 n_waves=10**9)), [], "road.n_waves"),
    # search space: duplicate keys, bad reference_static (silently accepted by `vbi run`)
    "search key twice": (_search(params=[{"key": "vehicles.0.speed_kmh", "low": 10.0, "high": 20.0},
                                         {"key": "vehicles.0.speed_kmh", "low": 30.0, "high": 40.0}]), [],
                         "search.params.1.key"),
    "search key with a negative index": (_search(params=[{"key": "vehicles.-1.speed_kmh", "low": 10.0,
                                                          "high": 20.0}]), [], "search.params.0.key"),
    "reference_static zero": (_search(reference_static={"mid": 0.0}), [], "search.reference_static.mid"),
    "reference_static of no effect": (_search(reference_static={"nope": 1.0}), [], "search.reference_static.nope"),
    # --set keys: a negative index set the last vehicle, empty parts were 'unknown key' of ''
    "--set negative index": (_same, ["--set", "vehicles.-1.speed_kmh=50"], "vehicles.-1.speed_kmh"),
    "--set empty key": (_same, ["--set", "=3"], "--set KEY"),
    "--set empty part": (_same, ["--set", "bridge..EI=3"], "bridge..EI"),
}

SEARCH_INPUTS = {     # `vbi search`: a bound the scenario rejects fails before any crossing, naming the bound
    "speed range off the allowed speeds": ({"key": "vehicles.0.speed_kmh", "low": 10.0, "high": 1e9},
                                           "search.params.0.high"),
    "negative EI bound": ({"key": "bridge.EI", "low": -1e9, "high": 1e10}, "search.params.0.low"),
    "integer key searched as a float": ({"key": "bridge.n_modes", "low": 1.0, "high": 3.0}, "bridge.n_modes"),
}

SWEEP_INPUTS = {
    "grid of 1e6 points": (["vehicles.0.speed_kmh=10:20:1000", "vehicles.0.entry_time=0:1:1000"], "grid"),
    "key swept twice": (["vehicles.0.speed_kmh=10:20:2", "vehicles.0.speed_kmh=30:40:2"], "vehicles.0.speed_kmh"),
    "key tied to itself": (["vehicles.0.speed_kmh,vehicles.0.speed_kmh=10:20:2"], "vehicles.0.speed_kmh"),
    "negative list index": (["vehicles.-1.speed_kmh=10:20:2"], "vehicles.-1.speed_kmh"),
}

STATS_INPUTS = {      # rejected before the first run (lognormal(1000, 1) was an OverflowError, exit 1)
    "lognormal overflow": ("vehicles.0.speed_kmh=lognormal(1000,1)", "lognormal(1000,1)"),
    "choice of an invalid value": ("vehicles.0.speed_kmh=choice(60,abc)", "vehicles.0.speed_kmh"),
    "uniform beyond the allowed speeds": ("vehicles.0.speed_kmh=uniform(50,1e12)", "vehicles.0.speed_kmh"),
    "unknown key": ("nope=uniform(1,2)", "nope"),
    "negative list index": ("vehicles.-1.speed_kmh=uniform(50,60)", "vehicles.-1.speed_kmh"),
}

VEHICLE_PARAMS = {    # `vbi vehicle scania-48t --param ...`: values that gave 0 Hz mechanisms or absurd dt
    "suspensions.leaf.k_s": "0",
    "modules.0.axles.0.spring_track": "0",
    "modules.0.axles.0.tyre_track": "0",
    "modules.0.axles.0.xi": "1e6",
    "hinges.0.xi_rear": "-100",
}


def run_main(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as stop:
            status = stop.code
    return status, out.getvalue(), err.getvalue().strip().splitlines()


def assert_exit_2_naming(argv, named: str) -> None:
    status, _, lines = run_main(argv)
    assert not any("Traceback" in line for line in lines), lines
    errors = [line for line in lines if ": error: " in line]
    assert status == 2 and len(errors) == 1, (status, lines)
    assert named in errors[0], errors[0]


@pytest.mark.parametrize("name", BAD_INPUTS)
def test_bad_scenario_inputs_exit_2_naming_the_key(tmp_path, name):
    change, args, named = BAD_INPUTS[name]
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(change(copy.deepcopy(BASE))))
    assert_exit_2_naming(["run", str(path), "--json", *args], named)


@pytest.mark.parametrize("name", SEARCH_INPUTS)
def test_bad_search_bounds_exit_2_before_any_crossing(tmp_path, name):
    param, named = SEARCH_INPUTS[name]
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps({**copy.deepcopy(BASE), "search": {"params": [param]}}))
    assert_exit_2_naming(["search", str(path), "--budget", "2", "--no-progress", "--no-record",
                          "--out", str(tmp_path / "out"), "--json"], named)


@pytest.mark.parametrize("name", SWEEP_INPUTS)
def test_bad_sweep_params_exit_2(tmp_path, name):
    params, named = SWEEP_INPUTS[name]
    path = tmp_path / "case.toml"
    path.write_text(CASE)
    argv = ["sweep", str(path), "--json", "--no-progress"]
    for p in params:
        argv += ["--param", p]
    assert_exit_2_naming(argv, named)


@pytest.mark.parametrize("name", STATS_INPUTS)
def test_bad_stats_vary_exit_2_before_the_first_run(tmp_path, name):
    vary, named = STATS_INPUTS[name]
    path = tmp_path / "case.toml"
    path.write_text(CASE)
    assert_exit_2_naming(["stats", str(path), "--runs", "2", "--no-progress", "--json", "--vary", vary], named)


@pytest.mark.parametrize("key", VEHICLE_PARAMS)
def test_degenerate_vehicle_data_exit_2(key):
    assert_exit_2_naming(["vehicle", "scania-48t", "--param", f"{key}={VEHICLE_PARAMS[key]}", "--json"], key)


def test_plate_mesh_total_is_bounded(tmp_path):
    path = tmp_path / "bridge.toml"
    path.write_text('[bridge]\nfile = "bridges/asvej.toml"\nmesh = [1000, 1000]\n')
    assert_exit_2_naming(["modes", str(path), "--json"], "bridge.mesh")


def test_road_csv_with_a_byte_order_mark_reads(tmp_path):
    (tmp_path / "road.csv").write_bytes("x,r_left,r_right\n-10,0,0\n40,0,0\n".encode("utf-8-sig"))
    raw = copy.deepcopy(BASE)
    raw["road"].update(profile="csv", file="road.csv")
    (tmp_path / "case.toml").write_text(tomli_w.dumps(raw))
    status, out, lines = run_main(["run", str(tmp_path / "case.toml"), "--json"])
    assert status == 0, lines
    assert json.loads(out)["effects"]


# Modal data files (.npz): each change of a valid export must fail in one line naming what is wrong
# (before: ValueError / IndexError / QhullError internal errors, or silent runs with nodes off the deck).
def _npz_change(**arrays):
    def change(z):
        z.update({k: (v(z) if callable(v) else v) for k, v in arrays.items()})
    return change


MODAL_INPUTS = {
    "no nodes": (_npz_change(x=np.array([]), y=np.array([]), mass=np.array([]),
                             shapes=lambda z: np.zeros((0, z["shapes"].shape[1])),
                             flexibility=np.zeros((0, 0))), "nodes"),
    "x 2-D": (_npz_change(x=lambda z: z["x"][:, None]), "x must be a 1-D array"),
    "shapes 1-D": (_npz_change(shapes=lambda z: z["shapes"][:, 0]), "shapes must be a 2-D array"),
    "nodes on one line": (_npz_change(x=lambda z: np.linspace(0.0, 20.0, z["x"].size),
                                      y=lambda z: np.linspace(0.0, 5.0, z["x"].size)), "one line"),
    "nodes at one position": (_npz_change(x=lambda z: np.zeros_like(z["x"])), "share a position"),
    "nodes off the deck": (_npz_change(x=lambda z: z["x"] - 100.0), "off the deck"),
    "length zero": (_npz_change(length=np.array(0.0)), "length"),
    "width negative": (_npz_change(width=np.array(-1.0)), "width"),
    "support off the deck": (_npz_change(supports_x=np.array([0.0, 100.0])), "supports_x"),
    "zero mode shape": (_npz_change(shapes=lambda z: np.zeros_like(z["shapes"])), "shapes column 1"),
    "zero nodal masses": (_npz_change(mass=lambda z: np.zeros_like(z["mass"])), "nodal masses"),
    "effect records of unequal length": (_npz_change(effect_name=np.array(["a", "b"]), effect_kind=np.array(["moment"]),
                                                     effect_x=np.array([5.0]), effect_y=np.array([1.0]),
                                                     effect_influence=lambda z: np.zeros((1, z["x"].size))),
                                         "one value per effect"),
    "effect record off the deck": (_npz_change(effect_name=np.array(["a"]), effect_kind=np.array(["moment"]),
                                               effect_x=np.array([100.0]), effect_y=np.array([1.0]),
                                               effect_influence=lambda z: np.zeros((1, z["x"].size))),
                                   "off the deck"),
}


@pytest.fixture(scope="module")
def modal_export(tmp_path_factory):
    folder = tmp_path_factory.mktemp("modal")
    (folder / "beam.toml").write_text(CASE)
    status, _, lines = run_main(["modes", str(folder / "beam.toml"), "--export", str(folder / "beam.npz"), "--json"])
    assert status == 0, lines
    return dict(np.load(folder / "beam.npz"))


@pytest.mark.parametrize("name", MODAL_INPUTS)
def test_bad_modal_data_exit_2(tmp_path, modal_export, name):
    change, named = MODAL_INPUTS[name]
    z = {k: v.copy() for k, v in modal_export.items()}
    change(z)
    np.savez(tmp_path / "modes.npz", **z)
    raw = copy.deepcopy(BASE)
    raw["bridge"] = {"model": "modal", "file": "modes.npz", "n_modes": 2, "damping_ratio": 0.02}
    (tmp_path / "case.toml").write_text(tomli_w.dumps(raw))
    assert_exit_2_naming(["run", str(tmp_path / "case.toml"), "--json"], named)
