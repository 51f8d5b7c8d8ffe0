"""Smoke test of `vbi bench --quick --json`: it runs and reports the keys (no timing assertions)."""
import json
import math
import subprocess
import sys

import pytest

BENCH_KEYS = {"crossings_per_s", "single_crossing_s", "speedup_vs_reference", "daf_rel_diff_vs_reference"}


def test_bench_quick_json_keys():
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "bench", "--quick", "--json"],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert BENCH_KEYS <= set(out)
    for key in BENCH_KEYS:
        assert isinstance(out[key], float) and math.isfinite(out[key]) and out[key] >= 0.0, (key, out[key])
    assert [r["batch_size"] for r in out["batch"]] == [1, 4]
    # the same crossing at the package defaults: Coulomb friction, the step chosen for rtol 1e-3, and
    # an error against dt / 2 (the quick run's converged run) that the chosen step keeps within rtol
    d = out["default_law"]["plate"]
    assert d["friction"] == "coulomb" and d["rtol"] == 1e-3 and d["batch_size"] == 4
    assert 0.5e-3 <= d["dt_s"] <= 2e-3 and d["converged_dt_s"] == d["dt_s"] / 2
    assert 0.0 < max(d["daf_error"], d["peak_error"]) <= d["rtol"]
    assert d["crossings_per_s"] > 0.0 and d["single_crossing_s"] > 0.0
    steal = out["host_steal_share"]
    assert steal is None or 0.0 <= steal <= 1.0


def test_steal_share_reads_the_hypervisors_column(tmp_path, monkeypatch):
    """``/proc/stat``'s first line: user nice system idle iowait irq softirq steal guest
    guest_nice; the guest columns are already inside user and nice."""
    from vbi_env import bench

    stat = tmp_path / "stat"
    monkeypatch.setattr(bench, "open", lambda path: open(stat), raising=False)
    stat.write_text("cpu  100 0 50 800 10 0 5 35 7 0\ncpu0 1 2 3\n")
    a = bench.cpu_ticks()
    assert a == bench.CpuTicks(steal=35, total=1000)
    stat.write_text("cpu  160 0 60 1100 10 0 5 65 9 0\n")
    b = bench.cpu_ticks()
    assert bench.steal_share(a, b) == pytest.approx(30 / 400)
    assert bench.steal_share(a, None) is None and bench.steal_share(b, a) is None


def test_bench_bad_scenario_exit_2():
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "bench", "--scenario", "no/such.toml", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def _direct_occupancy(system):
    """Wheel-steps on the deck and bridge-only tail steps from the kinematics
    kernel: each wheel's position at every step, and the steps after every
    wheel has passed the far end."""
    import numpy as np

    from vbi_env.coupling.kernels import vehicle_travel

    S, K = system.tables, system.kin
    V, L = S.vehicle, S.bridge.length
    n = int(system.n_steps[0])
    t = float(np.ravel(system.t0_s)[0]) + system.dt_s * np.arange(n)
    s, v, a = (np.zeros((V.n_vehicles, n)) for _ in range(3))
    vehicle_travel(t, np.zeros(n, dtype=np.int64), K, s, v, a)
    on = np.zeros(n)
    gone = np.ones(n, dtype=bool)
    for w in range(V.wheel_xi.shape[0]):
        veh = V.wheel_vehicle[w]
        d = K.direction[0, veh]
        x = K.x_entry[0, veh] + d * (s[veh] + V.wheel_xi[w])
        on += (x >= 0.0) & (x <= L)
        gone &= (x > L) if d > 0 else (x < 0.0)
    return float(on.sum()), int(gone.sum())


def test_useful_flops_agree_with_the_wheel_positions():
    """`vbi bench`'s useful work (each member's own wheels on the deck, the
    bridge alone in the tail) from L / (v dt) per wheel matches a count from
    every wheel's position at every step, for other speeds and timings too."""
    import pathlib

    from vbi_env.bench import deck_occupancy, useful_flops
    from vbi_env.coupling.kernels import flop_count
    from vbi_env.scenario import load_scenario
    from vbi_env.simulation import assemble

    path = pathlib.Path(__file__).resolve().parents[1] / "vbi_env" / "data" / "scenarios" / "asvej_beam_scania_goldhofer.toml"
    for overrides in (None, {"vehicles.0.speed_kmh": 31.0, "vehicles.1.speed_kmh": 47.5,
                             "vehicles.1.entry_time": 1.7, "free_vibration": 0.6}):
        sc = load_scenario(path, overrides)
        system = assemble([sc])
        S = system.tables
        count = flop_count(S)
        n = int(system.n_steps[0])
        nw = S.vehicle.wheel_xi.shape[0]
        occ = deck_occupancy(sc, n, S.bridge.length, S.vehicle.wheel_vehicle)
        on, tail = _direct_occupancy(system)
        assert abs(occ.on_wheel_steps / on - 1.0) < 0.01, (occ, on)
        assert abs(occ.tail_steps - tail) <= 0.01 * tail, (occ, tail)
        estimate = useful_flops(count, sc, n, S.bridge.length, S.vehicle.wheel_vehicle)
        direct = count.crossing(nw, n, on, tail)
        assert abs(estimate / direct - 1.0) < 0.01, (estimate, direct)
        assert estimate < 0.9 * count.step * n          # wheels are off the deck most of the run


WP_KEYS = {"scenario", "friction", "friction_note", "converged_dt_s", "converged_floor", "points", "skipped",
           "ratio_daf", "ratio_peak", "plot"}
POINT_KEYS = {"solver", "setting", "dt_s", "cpu_s", "daf_error", "peak_error", "nfev"}


def test_work_precision_quick_json_and_plot(tmp_path):
    """`vbi bench --work-precision --quick`: both curves, the documented keys, a figure,
    and vbi_env's errors falling as its step shrinks."""
    plot = tmp_path / "wp.png"
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "bench", "--work-precision", "--quick",
                        "--scenario", "vbi_env/data/scenarios/asvej_beam_scania_goldhofer.toml", "--friction", "none",
                        "--plot", str(plot), "--json"], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert WP_KEYS <= set(out) and out["friction"] == "none"
    assert plot.is_file() and plot.stat().st_size > 1000 and out["plot"] == str(plot)
    for point in out["points"]:
        assert POINT_KEYS <= set(point) and point["cpu_s"] > 0
    fixed = sorted((q for q in out["points"] if q["solver"] == "vbi_env"), key=lambda q: q["dt_s"])
    assert [q["dt_s"] for q in fixed] == [1e-3, 2e-3, 4e-3]
    assert fixed[0]["daf_error"] < fixed[-1]["daf_error"] and fixed[0]["peak_error"] < fixed[-1]["peak_error"]
    ivp = sorted((q for q in out["points"] if q["solver"] == "solve_ivp"), key=lambda q: q["setting"])
    assert [q["setting"] for q in ivp] == [1e-5, 1e-3] and ivp[0]["daf_error"] < ivp[1]["daf_error"]
    auto = [q for q in out["points"] if q["solver"] == "vbi_env auto"]
    assert auto and all(q["daf_error"] <= q["setting"] for q in auto)


def test_work_precision_options_need_the_flag():
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "bench", "--plot", "x.png", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--work-precision" in p.stderr and "Traceback" not in p.stderr


def test_equal_error_ratio_interpolates_in_log_log():
    """Two power-law curves e = c^-4 (fast) and e = (c / 100)^-4 (slow): the slow one costs
    100x at every error both reach."""
    from vbi_env.bench import PrecisionPoint, equal_error_ratio

    fast = [PrecisionPoint("vbi_env", c, c, c, c**-4.0, c**-4.0) for c in (1.0, 2.0, 4.0, 8.0)]
    slow = [PrecisionPoint("solve_ivp", c, None, c, (c / 100) ** -4.0, (c / 100) ** -4.0) for c in (200.0, 300.0, 1600.0)]
    r = equal_error_ratio(fast, slow)
    assert r["min"] == pytest.approx(100.0, rel=1e-9) and r["max"] == pytest.approx(100.0, rel=1e-9)
    assert r["error_range"] == pytest.approx([8.0**-4.0, 2.0**-4.0])
