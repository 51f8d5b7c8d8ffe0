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
