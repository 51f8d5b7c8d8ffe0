"""Superposition screening (vbi_env.search.screen) against coupled runs."""
from __future__ import annotations

import json

import numpy as np
import pytest

from vbi_env import simulate
from vbi_env.effects.daf import signed_extremes
from vbi_env.errors import ScenarioError
from vbi_env.scenario import load_scenario, scenario_from_dict
from vbi_env.search import run_search
from vbi_env.search.screen import (combo_extremes, pattern_refine, screen_grid, single_histories,
                                   top_local_maxima)
from vbi_env.search.space import SearchSpace, evaluate_params, prepare_base, shared_bridges
from vbi_env.simulation import simulate_batch
from vbi_env.validation import read_search_history


def two_force_raw(speeds_kmh=(36.0, 72.0), entry_s=0.3, search=True) -> dict:
    """Two constant forces crossing a 25 m simply supported beam in opposite
    directions; approach 5 m, so 36 and 72 km/h start 0.5 s and 0.25 s
    before their entries (whole solver steps)."""
    raw = {
        "name": "two-forces", "free_vibration": 0.2,
        "bridge": {"model": "beam", "spans": [25.0], "EI": 8.323e9, "mass_per_length": 2303.0, "width": 5.0,
                   "damping_ratio": 0.02, "n_modes": 4, "quasi_static_correction": True},
        "road": {"profile": "smooth", "approach_length": 5.0},
        "solver": {"dt": 0.001, "friction": "none"},
        "vehicles": [{"type": "force", "force": 100e3, "speed_kmh": speeds_kmh[0], "entry_time": 0.0},
                     {"type": "force", "force": 150e3, "speed_kmh": speeds_kmh[1], "entry_time": entry_s,
                      "direction": -1}],
        "effects": [{"name": "mid_deflection", "kind": "deflection", "x": 12.5},
                    {"name": "quarter_moment", "kind": "moment", "x": 6.25}],
    }
    if search:
        raw["search"] = {"objective": "peak", "params": [
            {"key": "vehicles.0.speed_kmh", "low": 36.0, "high": 90.0},
            {"key": "vehicles.1.speed_kmh", "low": 36.0, "high": 72.0},
            {"key": "vehicles.1.entry_time", "low": -0.5, "high": 0.5}]}
    return raw


def screened_vs_coupled(raw: dict, tmp_path):
    """Extremes of the shifted sums of the single runs and of the coupled run
    of the scenario ``raw`` (its own speeds and entry time)."""
    base = prepare_base(scenario_from_dict(raw, base_dir=tmp_path))
    space = SearchSpace.from_scenario(base)
    v0, v1 = base.vehicles
    low = np.array([v0.speed_mps * 3.6, v1.speed_mps * 3.6, v1.entry_time_s])
    pinned = SearchSpace(space.keys, low, low, space.objective)
    grid = screen_grid(base, pinned, [1, 1], n_offsets=1)
    grid = type(grid)(tuple(np.array([s]) for s in low[:2]), (np.array([0.0]), np.array([v1.entry_time_s])))
    singles, _ = single_histories(base, grid)
    ext = combo_extremes(singles, grid, (0, 0), [[0, 0]], base.dt_s, stride=1)
    [res] = simulate_batch([base], bridges=shared_bridges())
    static = np.array([e["static_extreme"] for e in res.effects])
    dynamic = np.array([e["dynamic_extreme"] for e in res.effects])
    st, dyn = signed_extremes(ext.dyn_max[0], ext.dyn_min[0], ext.st_max[0], ext.st_min[0])
    return st, dyn, static, dynamic


def test_static_and_force_histories_superpose_exactly(tmp_path):
    # aligned grids: static effects depend on positions only, force vehicles have no interaction
    st, dyn, static, dynamic = screened_vs_coupled(two_force_raw(), tmp_path)
    np.testing.assert_allclose(st, static, rtol=1e-9)
    np.testing.assert_allclose(dyn, dynamic, rtol=1e-9)
    assert np.all(np.abs(dyn / st - 1.0) > 1e-4)           # a real dynamic part, not a static copy


def test_force_screening_error_small_off_grid(tmp_path):
    # 47.3 and 61.1 km/h start off the step grid: only the linear interpolation of the histories differs
    st, dyn, static, dynamic = screened_vs_coupled(two_force_raw((47.3, 61.1), 0.1234), tmp_path)
    np.testing.assert_allclose(dyn, dynamic, rtol=2e-3)
    np.testing.assert_allclose(st, static, rtol=2e-3)


def test_screen_method_budget_and_replay(tmp_path):
    sc = tmp_path / "two.toml"
    import tomli_w

    sc.write_text(tomli_w.dumps(two_force_raw()))
    r = run_search(sc, method="screen", budget=14, seed=1, out_dir=tmp_path / "out", progress=False)
    assert r["crossings"] <= 14
    rows = r["history"]
    assert len(rows) == r["crossings"] >= 8                  # 7 single runs (budget // 2) + verifications
    replay = simulate(load_scenario(r["best_scenario"]), record_history=False)
    assert replay.objective == pytest.approx(r["best_objective"], rel=1e-9)
    assert r["best_objective"] == max(h["objective"] for h in rows)
    # strict JSON: the auxiliary rows' -inf scores are written as null and read back as -inf
    text = (tmp_path / "out" / "history.json").read_text()
    saved = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    aux = [h for h in saved["history"] if h["info"].get("auxiliary")]
    assert aux and all(h["objective"] is None for h in aux)
    assert read_search_history(tmp_path / "out" / "history.json")["history"][0]["objective"] == float("-inf")
    again = run_search(sc, method="screen", budget=14, seed=1, out_dir=tmp_path / "out", progress=False)
    assert again["best_objective"] == r["best_objective"]       # resumed from the strict file


def test_screen_refuses_other_parameters(tmp_path):
    raw = two_force_raw()
    raw["search"]["params"].append({"key": "vehicles.1.lateral_position", "low": 1.0, "high": 4.0})
    import tomli_w

    sc = tmp_path / "bad.toml"
    sc.write_text(tomli_w.dumps(raw))
    with pytest.raises(ScenarioError, match="lateral_position"):
        run_search(sc, method="screen", budget=10, out_dir=tmp_path / "out", progress=False)


def test_pattern_refine_finds_a_smooth_maximum():
    peak = np.array([0.3, -0.2])

    def f(X):
        return 1.0 - np.sum((np.atleast_2d(X) - peak) ** 2 * [1.0, 4.0], axis=1)

    x, best, hist = pattern_refine(f, np.zeros(2), 1.0 - 0.09 - 0.16, np.full(2, -1.0), np.full(2, 1.0),
                                   np.full(2, 0.25), np.full(2, 1e-3), 500)
    np.testing.assert_allclose(x, peak, atol=2e-3)
    assert hist[-1]["evals"] <= 500


def test_local_maxima_are_distinct_peaks():
    v = np.zeros((9, 9))
    v[2, 2], v[2, 3], v[6, 6] = 3.0, 2.9, 2.0               # (2, 3) is a shoulder of (2, 2), not a peak
    idx = top_local_maxima(v, 2)
    assert [tuple(i) for i in idx] == [(2, 2), (6, 6)]


def test_screened_objective_matches_coupled_for_forces(tmp_path):
    # the method's own numbers: screened vs coupled objective of the verified candidates
    import tomli_w

    sc = tmp_path / "two.toml"
    sc.write_text(tomli_w.dumps(two_force_raw()))
    r = run_search(sc, method="screen", budget=20, seed=0, out_dir=tmp_path / "o", progress=False)
    import json

    notes = json.loads((tmp_path / "o" / "history.json").read_text())["notes"]["screen"]
    assert notes["verified"] >= 5
    assert np.max(np.abs(notes["screen_rel_error"])) < 2e-3
    base = prepare_base(load_scenario(sc))
    space = SearchSpace.from_scenario(base)
    got, _ = evaluate_params(base, space, [list(r["best_info"]["params"].values())])
    assert got[0]["objective"] == pytest.approx(r["best_objective"], rel=1e-12)
