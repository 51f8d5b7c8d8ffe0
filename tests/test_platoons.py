"""Platoons: ``vehicles.N.gap_m`` places vehicle N behind vehicle N-1 (issue 12, item 2)."""
import numpy as np
import pytest

from vbi_env.bridge import build_bridge
from vbi_env.errors import ScenarioError
from vbi_env.scenario import load_scenario, scenario_from_dict, with_overrides
from vbi_env.simulation import placements, simulate
from vbi_env.sweep import run_sweep

BEAM = {"model": "beam", "spans": [20.0], "EI": 1.0e10, "mass_per_length": 10000.0, "width": 10.0,
        "damping_ratio": 0.02, "n_modes": 2, "quasi_static_correction": True}
#: Scania front axle -> last trailer axle (data file): 1.25 + 1.80 (fifth wheel behind the
#: tractor CG) + 5.61 (kingpin ahead of the trailer CG) + 4.76 (last axle behind it)
SCANIA_LENGTH_M = 1.25 + 1.80 + 5.61 + 4.76


def scenario(vehicles, **extra):
    raw = {"name": "platoon", "free_vibration": 0.2, "bridge": BEAM, "road": {"approach_length": 2.0},
           "solver": {"dt": 0.002}, "vehicles": vehicles, **extra}
    return scenario_from_dict(raw)


def test_entry_time_hand_computation():
    sc = scenario([{"type": "scania-48t", "speed_kmh": 72.0, "entry_time": 0.4, "lateral_position": 2.5},
                   {"type": "scania-48t", "speed_kmh": 50.0, "gap_m": 12.0},
                   {"type": "force", "force": 1e5, "speed_kmh": 60.0, "gap_m": 3.0}])
    p = placements(sc, build_bridge(sc.bridge, sc.base_dir))
    t1 = 0.4 + (12.0 + SCANIA_LENGTH_M) / 20.0                 # leader at 72 km/h = 20 m/s
    t2 = t1 + (3.0 + SCANIA_LENGTH_M) / (50.0 / 3.6)           # its leader is vehicle 1 at 50 km/h
    assert [q.entry_time_s for q in p] == pytest.approx([0.4, t1, t2], abs=1e-12)
    assert [q.direction for q in p] == [1, 1, 1]
    assert [q.lateral_position_m for q in p] == [2.5, 2.5, 2.5]     # from the leader


def test_follower_keys_and_errors():
    lead = {"type": "force", "force": 1e5, "speed_kmh": 60.0, "direction": -1, "lateral_position": 7.0}
    sc = scenario([lead, {"type": "force", "force": 1e5, "speed_kmh": 60.0, "gap_m": 5.0, "lateral_position": 3.0}])
    assert sc.vehicles[1].direction == -1 and sc.vehicles[1].lateral_position_m == 3.0
    with pytest.raises(ScenarioError, match="entry_time or gap_m"):
        scenario([lead, {"type": "force", "force": 1e5, "speed_kmh": 60.0, "gap_m": 5.0, "entry_time": 1.0}])
    with pytest.raises(ScenarioError, match="no leader"):
        scenario([{**lead, "gap_m": 5.0}])
    with pytest.raises(ScenarioError, match="follows its leader"):
        scenario([lead, {"type": "force", "force": 1e5, "speed_kmh": 60.0, "gap_m": 5.0, "direction": 1}])
    with pytest.raises(ScenarioError, match="gap_m"):
        scenario([lead, {"type": "force", "force": 1e5, "speed_kmh": 60.0, "gap_m": -1.0}])
    # --set / sweeps: setting gap_m replaces entry_time and vice versa
    timed = scenario([lead, {"type": "force", "force": 1e5, "speed_kmh": 60.0, "entry_time": 1.0}])
    gapped = with_overrides(timed, {"vehicles.1.gap_m": 8.0})
    assert gapped.vehicles[1].gap_m == 8.0 and "entry_time" not in gapped.raw["vehicles"][1]
    back = with_overrides(gapped, {"vehicles.1.entry_time": 2.0})
    assert back.vehicles[1].gap_m is None and back.vehicles[1].entry_time_s == 2.0


def test_two_force_platoon_static_history_is_shifted_superposition():
    v_kmh, gap = 54.0, 7.0
    lead = {"type": "force", "force": 1.0e5, "speed_kmh": v_kmh, "entry_time": 0.0}
    follow = {"type": "force", "force": 0.6e5, "speed_kmh": v_kmh}
    both = simulate(scenario([lead, {**follow, "gap_m": gap}]))
    alone_a = simulate(scenario([lead]))
    alone_b = simulate(scenario([{**follow, "entry_time": 0.0}]))
    delay = gap / (v_kmh / 3.6)             # a force has no length: its last axle is its front axle
    t = both.history["time_s"]
    for e in range(both.history["effect_static"].shape[1]):
        a = np.interp(t, alone_a.history["time_s"], alone_a.history["effect_static"][:, e], left=0.0, right=0.0)
        b = np.interp(t - delay, alone_b.history["time_s"], alone_b.history["effect_static"][:, e],
                      left=0.0, right=0.0)
        total = both.history["effect_static"][:, e]
        scale = np.abs(total).max()
        assert np.abs(total - (a + b)).max() <= 1e-3 * scale      # 4e-4 here: sampling on shifted grids
        # a delay one time step (2 ms, 3 cm) off fails that tolerance
        b_late = np.interp(t - delay - 0.002, alone_b.history["time_s"], alone_b.history["effect_static"][:, e],
                           left=0.0, right=0.0)
        assert np.abs(total - (a + b_late)).max() > 1e-3 * scale


def test_gap_is_sweepable():
    lead = {"type": "force", "force": 1.0e5, "speed_kmh": 60.0}
    sc = scenario([lead, {"type": "force", "force": 1.0e5, "speed_kmh": 60.0, "entry_time": 0.5}])
    out = run_sweep(sc, [("vehicles.1.gap_m", 5.0, 40.0, 3)], progress=False)
    assert [r["vehicles.1.gap_m"] for r in out["rows"]] == [5.0, 22.5, 40.0]
    peaks = [r["span1_mid_deflection.dynamic_extreme"] for r in out["rows"]]
    assert abs(peaks[0]) > abs(peaks[2])        # close followers load the span together


def test_gap_is_searchable(tmp_path):
    from vbi_env.search import run_search

    lead = {"type": "force", "force": 1.0e5, "speed_kmh": 60.0}
    space = {"params": [{"key": "vehicles.1.gap_m", "low": 2.0, "high": 30.0}]}
    sc = scenario([lead, {"type": "force", "force": 1.0e5, "speed_kmh": 60.0, "gap_m": 10.0}], search=space)
    out = run_search(sc, "grid", 3, seed=0, out_dir=tmp_path, progress=False)
    assert sorted(r["params"]["vehicles.1.gap_m"] for r in out["history"]) == [2.0, 16.0, 30.0]
    best = load_scenario(out["best_scenario"])
    assert best.vehicles[1].gap_m in (2.0, 16.0, 30.0)


@pytest.mark.parametrize("extra, message", [
    ("gap_m = -1.0", r"s\.toml:{gap}: vehicles\.1\.gap_m = -1\.0: expected a number in \[0, 10000\]$"),
    ("gap_m = 3.0\ndirection = -1", r"s\.toml:{next}: vehicles\.1\.direction = -1: expected 1 \(a vehicle placed by "
                                    r"gap_m follows its leader, vehicles\.0\)$"),
    ("gap_m = 3.0\nentry_time = 1.0", r"s\.toml:{table}: vehicles\.1: give entry_time or gap_m, not both$"),
])
def test_follower_errors_name_file_and_line(tmp_path, extra, message):
    lines = ['[bridge]', 'model = "beam"', "spans = [20.0]", "EI = 1.0e10", "mass_per_length = 10000.0",
             "[[vehicles]]", 'type = "force"', "force = 1e5", "speed_kmh = 60.0",
             "[[vehicles]]", 'type = "force"', "force = 1e5", "speed_kmh = 60.0", *extra.split("\n")]
    path = tmp_path / "s.toml"
    path.write_text("\n".join(lines) + "\n")
    pattern = message.format(table=10, gap=14, next=15)
    with pytest.raises(ScenarioError, match=pattern):
        load_scenario(path)
