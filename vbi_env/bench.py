"""The performance benchmark (``vbi bench``).

One run measures, on the benchmark scenario (Scania + Goldhofer in opposite
directions, 3 modes + quasi-static correction, ISO 8608 class B, dt = 1 ms,
whole crossing + 1 s free vibration; default the packaged ``asvej_bench``, the plate Åsvej model):

* ``single_crossing_s`` - wall time of one :func:`vbi_env.simulate` call
  (assembly + RK4 integration + results, bridge prebuilt, numba compiled;
  best of ``repeats``), with the split in ``single_breakdown_s``,
* ``crossings_per_s`` - batched throughput of :func:`vbi_env.simulate_batch`
  (best over the batch sizes; every size in ``batch``), members differing in
  speeds and entry times,
* ``reference_s`` - the tight-tolerance ``solve_ivp`` reference
  (:func:`vbi_env.solver.reference.integrate_reference`, DOP853, rtol 1e-9)
  of the same crossing, ``speedup_vs_reference = reference_s / single_crossing_s``,
* ``daf_rel_diff_vs_reference`` - max over effects of |DAF_fast / DAF_ref - 1|,
* ``flops_per_member_step`` / ``gflops_best`` - the formulation's count (every
  wheel on the deck) and the rate it implies, against ``peak_gflops_matmul``
  (a dense matmul timed in the same run); ``useful_flops_per_member_step`` /
  ``useful_gflops_best`` - the work the members need (:func:`useful_flops`).

* ``default_law`` - the same crossings (plate, and the beam in a full run) at
  the package defaults, the accuracy-chosen step and Coulomb friction
  (:func:`default_law_case`): the step, a single crossing, batch-64 throughput
  and the error against a run converged in dt.

Optionally (``workers``) the throughput of local worker processes
(:class:`vbi_env.executors.ProcessExecutor`) on the largest batch.

``vbi bench --work-precision`` (:func:`run_work_precision`) draws instead the
work-precision diagram of the crossing: the max relative DAF and peak errors
against a run converged in dt, over CPU seconds per crossing, for vbi_env at
several fixed steps and at ``solver.dt = "auto"``, and for solve_ivp at rtol
1e-3 .. 1e-9 on the same model; it reads off solve_ivp's cost over vbi_env's
at equal error.
"""
from __future__ import annotations

import os
import pathlib
import sys
import time
from typing import NamedTuple

import numpy as np

from .packaged import scenario_path

TARGETS = {"crossings_per_s": 100.0, "single_crossing_s": 0.060, "speedup_vs_reference": 100.0,
           "daf_rel_diff_vs_reference": 0.005, "batch64_member_cost_ratio": 4.0,
           "beam_cold_crossing_s": 0.080, "beam_crossings_per_s": 300.0}
"""Issue targets on 2 cores (plate bench unless named beam)."""
DEFAULT_SCENARIO = "asvej_bench"                     # packaged scenarios (vbi_env.packaged)
BEAM_SCENARIO = "asvej_beam_scania_goldhofer"
BATCH_SIZES = (1, 16, 64, 256)
QUICK_BATCH_SIZES = (1, 4)
PEAK_MATMUL_N = 1536            # dense matmul timed for the machine's peak GFLOP/s


def default_scenario_path() -> pathlib.Path:
    """The packaged ``asvej_bench`` scenario."""
    return scenario_path(DEFAULT_SCENARIO)


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _search_bounds(sc):
    """(key, low, high) of the members' varied parameters: speeds and entry times
    (the scenario's search space where it names them, else +-30 % / +-1 s)."""
    keys = []
    params = {p.key: (p.low, p.high) for p in getattr(sc.search, "params", ())} if sc.search else {}
    for i, v in enumerate(sc.vehicles):
        kmh = v.speed_mps * 3.6
        k = f"vehicles.{i}.speed_kmh"
        keys.append((k, *params.get(k, (0.7 * kmh, 1.3 * kmh))))
        if i > 0:
            k = f"vehicles.{i}.entry_time"
            keys.append((k, *params.get(k, (v.entry_time_s - 1.0, v.entry_time_s + 1.0))))
    return keys


def batch_members(sc, n: int, seed: int = 0) -> list:
    """``n`` variants of ``sc`` with speeds and entry times drawn in their bounds
    (a fixed-seed Latin-hypercube-like sample, so runs are repeatable)."""
    from .scenario import with_overrides

    if n == 1:
        return [sc]
    rng = np.random.default_rng(seed)
    bounds = _search_bounds(sc)
    out = []
    cols = [rng.permutation(n) for _ in bounds]
    for m in range(n):
        ov = {}
        for (key, lo, hi), col in zip(bounds, cols):
            u = (col[m] + rng.random()) / n
            val = lo + u * (hi - lo)
            ov[key] = round(float(val), 4)
        out.append(with_overrides(sc, ov))
    return out


def _dafs(results_effects) -> np.ndarray:
    return np.array([np.nan if e["daf"] is None else e["daf"] for e in results_effects], float)


def _single(sc, bridge, repeats: int) -> dict:
    """Best-of-``repeats`` single crossing (bridge prebuilt) and its parts."""
    from .simulation import assemble, collect_results, run_system

    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        system = assemble([sc], bridge=bridge)
        t1 = time.perf_counter()
        monitor, _ = run_system(system)
        t2 = time.perf_counter()
        res = collect_results([sc], system, monitor, t2 - t0, None)[0]
        t3 = time.perf_counter()
        if best is None or t3 - t0 < best["single_crossing_s"]:
            best = {"single_crossing_s": t3 - t0, "system": system, "result": res,
                    "breakdown": {"assemble_s": t1 - t0, "integrate_s": t2 - t1, "results_s": t3 - t2}}
    best["integrate_us_per_step"] = best["breakdown"]["integrate_s"] / int(best["system"].n_steps[0]) * 1e6
    return best


def _batched(sc, sizes, count, tables, quiet: bool) -> list:
    """Throughput of :func:`vbi_env.simulate_batch` per batch size, with the
    cost per member-step (ns) and the GFLOP/s it implies: of the formulation
    (``gflops``, every wheel on the deck) and of the members' useful work
    (``useful_gflops``, :func:`useful_flops`); ``count`` is the
    :class:`~vbi_env.coupling.kernels.FlopCount` of ``tables``."""
    from .simulation import simulate_batch

    rows = []
    bridges: dict = {}
    simulate_batch([sc], bridges=bridges)            # prime the bridge cache of simulate_batch
    for n in sizes:
        members = batch_members(sc, n, seed=n)
        t0 = time.perf_counter()
        out = simulate_batch(members, bridges=bridges)
        wall = time.perf_counter() - t0
        steps = int(sum(r.n_steps for r in out))
        useful = [_useful_flops_of(count, m, r.n_steps, tables) for m, r in zip(members, out)]
        rows.append({"batch_size": n, "wall_s": wall, "crossings_per_s": n / wall,
                     "ns_per_member_step": wall / steps * 1e9, "us_per_member_step": wall / steps * 1e6,
                     "gflops": count.step * steps / wall / 1e9,
                     "useful_gflops": None if None in useful else sum(useful) / wall / 1e9})
        _log(f"bench: batch {n:4d}: {wall:7.2f} s, {n / wall:8.1f} crossings/s, "
             f"{wall / steps * 1e9:8.0f} ns/member-step", quiet)
    return rows


def _scaling(rows) -> float | None:
    """Per-member cost of batch 1 over that of batch 64 (or the largest batch)."""
    one = [r for r in rows if r["batch_size"] == 1]
    big = [r for r in rows if r["batch_size"] == 64] or [max(rows, key=lambda r: r["batch_size"])]
    if not one or big[0]["batch_size"] == 1:
        return None
    return one[0]["ns_per_member_step"] / big[0]["ns_per_member_step"]


class DeckOccupancy(NamedTuple):
    """How much of a crossing its wheels spend on the deck."""

    on_wheel_steps: float   # wheel-steps with the wheel on the deck, summed over the wheels
    tail_steps: int         # last steps with every wheel past the deck (the bridge alone)


def deck_occupancy(scenario, n_steps: int, bridge_length_m: float, wheel_vehicle) -> DeckOccupancy | None:
    """The :class:`DeckOccupancy` of a constant-speed crossing of ``n_steps``
    steps: a wheel of a vehicle at speed ``v`` is on the deck for ``L / (v dt)``
    steps, and the last ``free_vibration / dt`` steps are the bridge alone.
    None for a vehicle with a speed profile."""
    if any(v.speed_profile for v in scenario.vehicles):
        return None
    dt = scenario.dt_s
    tail = min(n_steps, round(scenario.free_vibration_s / dt))
    speeds = [v.speed_mps for v in scenario.vehicles]
    on = sum(min(bridge_length_m / (speeds[int(veh)] * dt), n_steps - tail) for veh in wheel_vehicle)
    return DeckOccupancy(on, tail)


def useful_flops(count, scenario, n_steps: int, bridge_length_m: float, wheel_vehicle) -> float | None:
    """Flops a constant-speed crossing needs over its ``n_steps`` steps
    (``count``: :class:`~vbi_env.coupling.kernels.FlopCount`): the deck work of
    its own wheels while they are on the deck only (:func:`deck_occupancy`),
    and the bridge alone in its free vibration.  A block's lanes also do the
    deck work of wheels on the deck in another lane; a GFLOP/s from this count
    is the rate of useful work.  None for a vehicle with a speed profile."""
    occ = deck_occupancy(scenario, n_steps, bridge_length_m, wheel_vehicle)
    if occ is None:
        return None
    return count.crossing(len(wheel_vehicle), n_steps, occ.on_wheel_steps, occ.tail_steps)


def _useful_flops_of(count, scenario, n_steps: int, tables) -> float | None:
    """:func:`useful_flops` with the bridge length and wheels of ``tables``."""
    return useful_flops(count, scenario, n_steps, tables.bridge.length, tables.vehicle.wheel_vehicle)


def measure_peak_gflops(n: int = PEAK_MATMUL_N, repeats: int = 3) -> float:
    """The machine's dense double-precision peak, measured: best GFLOP/s of an
    ``n x n`` matmul (numpy's BLAS on every core)."""
    rng = np.random.default_rng(0)
    a, b = rng.random((n, n)), rng.random((n, n))
    a @ b
    best = min(_timed(lambda: a @ b) for _ in range(repeats))
    return 2.0 * n**3 / best / 1e9


#: A timing sample is quiet when the hypervisor gave less than this share of the
#: CPUs' time to other guests while it ran (:func:`steal_share`).
QUIET_STEAL_SHARE = 0.05


class CpuTicks(NamedTuple):
    """Clock ticks of all CPUs since boot (``/proc/stat``)."""

    steal: int      # time the hypervisor ran other guests on this machine's CPUs
    total: int      # all time, steal included


def cpu_ticks() -> CpuTicks | None:
    """The :class:`CpuTicks` now, or None where ``/proc/stat`` is absent (not Linux)."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    ticks = [int(x) for x in fields[1:]]
    # user nice system idle iowait irq softirq steal [guest guest_nice, already inside user and nice]
    return CpuTicks(ticks[7] if len(ticks) > 7 else 0, sum(ticks[:8]))


def steal_share(before: CpuTicks | None, after: CpuTicks | None) -> float | None:
    """Share of the CPUs' time between two :func:`cpu_ticks` readings that the
    hypervisor gave to other guests (0 on a machine of its own); None without
    readings.  A timing taken while it is high measures the neighbours too."""
    if before is None or after is None or after.total <= before.total:
        return None
    return (after.steal - before.steal) / (after.total - before.total)


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def _reference(system, fast_daf, single_s, rtol: float, reference_steps, quiet: bool) -> dict:
    """The tight-tolerance solve_ivp reference of member 0 and its DAF agreement
    (over the first ``reference_steps`` steps when given)."""
    import dataclasses

    from .effects.daf import daf, signed_extremes
    from .simulation import run_system
    from .solver.reference import integrate_reference

    n_steps = int(system.n_steps[0])
    ref_system, fast_s = system, single_s
    if reference_steps and reference_steps < n_steps:
        ref_system = dataclasses.replace(system, n_steps=np.minimum(system.n_steps, int(reference_steps)))
        t0 = time.perf_counter()
        m_fast, _ = run_system(ref_system)
        fast_s = time.perf_counter() - t0
        st, dy = signed_extremes(m_fast.dyn_max, m_fast.dyn_min, m_fast.st_max, m_fast.st_min)
        fast_daf = daf(st, dy)[0]
    t0 = time.perf_counter()
    # at the fast path's residual rank: the full rank (252 on the plate) costs 10x more per
    # evaluation; tests/test_solver.py and vbi validate check the truncation against full rank
    mon = integrate_reference(ref_system, 0, rtol=rtol, atol=rtol * 1e-3, full_rank=False)
    ref_s = time.perf_counter() - t0
    st, dy = signed_extremes(mon.dyn_max, mon.dyn_min, mon.st_max, mon.st_min)
    ref_daf = daf(st, dy)[0]
    ok = np.isfinite(ref_daf) & np.isfinite(fast_daf)
    diff = float(np.max(np.abs(fast_daf[ok] / ref_daf[ok] - 1.0))) if ok.any() else None
    nfev = getattr(mon, "reference_nfev", None)
    _log(f"bench: solve_ivp reference (rtol {rtol:g}, {int(ref_system.n_steps[0])} steps) {ref_s:.2f} s, "
         f"{nfev} evaluations; max |DAF/DAF_ref - 1| = {'-' if diff is None else format(diff, '.2e')}", quiet)
    return {"reference_s": ref_s, "reference_nfev": nfev, "speedup_vs_reference": ref_s / fast_s,
            "reference_steps": int(ref_system.n_steps[0]), "daf_rel_diff_vs_reference": diff}


def _beam_case(path, sizes, quiet: bool) -> dict:
    """The two-truck two-span beam: a cold crossing (numba warm, bridge built
    from scratch in a fresh cache folder) and batched throughput."""
    import tempfile

    from .bridge import build_bridge
    from .coupling.kernels import flop_count
    from .scenario import load_scenario
    from .simulation import assemble, simulate, simulate_batch

    sc = load_scenario(path)
    simulate(sc, record_history=False)                       # numba warm for this case
    simulate_batch(batch_members(sc, 2, seed=0))
    old = os.environ.get("VBI_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["VBI_CACHE_DIR"] = tmp                    # a cold disk cache
        try:
            t0 = time.perf_counter()
            simulate(sc, record_history=False, bridge=build_bridge(sc.bridge, sc.base_dir))
            cold = time.perf_counter() - t0
        finally:
            if old is None:
                os.environ.pop("VBI_CACHE_DIR", None)
            else:
                os.environ["VBI_CACHE_DIR"] = old
    _log(f"bench: beam two-truck crossing, cold (bridge not cached): {cold * 1e3:.1f} ms", quiet)
    system = assemble([sc])
    tables, n_steps = system.tables, int(system.n_steps[0])
    count = flop_count(tables)
    useful = _useful_flops_of(count, sc, n_steps, tables)
    rows = _batched(sc, sizes, count, tables, quiet)
    best = max(rows, key=lambda r: r["crossings_per_s"])
    return {"scenario": str(path), "cold_crossing_s": cold, "batch": rows, "crossings_per_s": best["crossings_per_s"],
            "flops_per_member_step": count.step, "useful_flops_per_member_step": None if useful is None else useful / n_steps,
            "batch64_member_cost_ratio": _scaling(rows)}


#: The package defaults that the benchmark's scenarios fix otherwise (``dt`` = 1 ms, the tanh law).
DEFAULT_LAW = {"solver.dt": "auto", "solver.friction": "coulomb"}
#: Batch size of the default-law throughput, and the step divisor of its converged run.
DEFAULT_LAW_BATCH, DEFAULT_LAW_CONVERGED = 64, 8


def default_law_case(path, overrides=None, *, batch_size: int = DEFAULT_LAW_BATCH,
                     converged_divisor: int = DEFAULT_LAW_CONVERGED, repeats: int = 3, quiet: bool = False) -> dict:
    """The benchmark crossing at the package defaults (:data:`DEFAULT_LAW`: the
    accuracy-chosen step at the scenario's ``solver.rtol``, 1e-3 unless it sets
    one, and Coulomb friction), where the benchmark itself fixes ``dt`` = 1 ms
    and the tanh law.

    Returns ``{friction, rtol, dt_s, dt_limited_by, single_crossing_s (bridge
    prebuilt, best of repeats), batch_size, crossings_per_s, converged_dt_s,
    daf_error, peak_error}``: the errors are the largest relative DAF and peak
    errors over the effects against the same law at ``dt_s / converged_divisor``,
    so the throughput is read at a measured accuracy.
    """
    from .bridge import build_bridge
    from .coupling.kernels import flop_count
    from .scenario import load_scenario, with_overrides
    from .simulation import simulate

    sc = load_scenario(path, {**dict(overrides or {}), **DEFAULT_LAW})
    bridge = build_bridge(sc.bridge, sc.base_dir)
    simulate(sc, record_history=False, bridge=bridge)                  # warm: kernels, tables
    one = _single(sc, bridge, repeats)
    tables = one["system"].tables
    batch = _batched(sc, (batch_size,), flop_count(tables), tables, quiet)[0]
    conv_dt = sc.dt_s / converged_divisor
    converged = simulate(with_overrides(sc, {"solver.dt": conv_dt}), record_history=False, bridge=bridge)
    daf_error, peak_error = _errors(one["result"].effects, converged.effects)
    out = {"friction": sc.friction, "rtol": sc.step.rtol, "dt_s": sc.dt_s, "dt_limited_by": sc.step.limited_by,
           "single_crossing_s": one["single_crossing_s"], "batch_size": batch_size,
           "crossings_per_s": batch["crossings_per_s"], "converged_dt_s": conv_dt,
           "daf_error": daf_error, "peak_error": peak_error}
    _log(f"bench: {sc.name} at the defaults ({sc.friction} friction, dt {sc.dt_s * 1e3:.3g} ms: "
         f"{sc.step.limited_by}): single {out['single_crossing_s'] * 1e3:.1f} ms, batch {batch_size} "
         f"{out['crossings_per_s']:.1f} crossings/s, error {max(daf_error, peak_error):.1e} against dt / "
         f"{converged_divisor}", quiet)
    return out


def run_bench(scenario: str | os.PathLike | None = None, *, quick: bool = False, batch_sizes=None,
              repeats: int | None = None, reference: bool = True, rtol: float | None = None,
              workers: int | None = None, quiet: bool = False, overrides: dict | None = None,
              reference_steps: int | None = None, beam: bool = True) -> dict:
    """Run the benchmark; returns the ``vbi bench --json`` dict.

    Phases: build and warm up, single crossing, batched throughput (cost per
    member-step, GFLOP/s against the measured matmul peak), optional worker
    processes, the solve_ivp reference, the beam two-truck case.
    """
    import numba

    from .bridge import build_bridge
    from .coupling.kernels import flop_count
    from .scenario import load_scenario
    from .simulation import simulate, simulate_batch

    path = scenario_path(scenario) if scenario else default_scenario_path()
    overrides = dict(overrides or {})
    if quick:       # smoke run: short run-up and free vibration, so the reference window sees the deck
        overrides.setdefault("road.approach_length", 5.0)
        overrides.setdefault("free_vibration", 0.2)
    sc = load_scenario(path, overrides or None)
    sizes = tuple(batch_sizes or (QUICK_BATCH_SIZES if quick else BATCH_SIZES))
    repeats = int(repeats or (1 if quick else 3))
    rtol = float(rtol or (1e-6 if quick else 1e-9))
    # the reference is stiffness-limited (friction regularisation): in --quick mode it and the fast
    # solver it is compared with cover only the first ``reference_steps`` steps of the crossing
    reference_steps = reference_steps or (1500 if quick else None)
    t_all = time.perf_counter()
    ticks0 = cpu_ticks()

    t = time.perf_counter()
    bridge = build_bridge(sc.bridge, sc.base_dir)
    bridge_s = time.perf_counter() - t
    t = time.perf_counter()
    warm = simulate(sc, record_history=False, bridge=bridge)         # numba: load the cache / compile
    simulate_batch(batch_members(sc, 2, seed=0))                      # ... and the SIMD block kernels
    warmup_s = time.perf_counter() - t
    _log(f"bench: {sc.name}: {warm.n_steps} steps of {sc.dt_s * 1e3:g} ms ({warm.sim_time_s:.2f} s simulated), "
         f"bridge built in {bridge_s:.2f} s, warm-up {warmup_s:.2f} s", quiet)

    one = _single(sc, bridge, repeats)
    system, res, breakdown = one["system"], one["result"], one["breakdown"]
    single_s, n_steps = one["single_crossing_s"], int(system.n_steps[0])
    _log(f"bench: single crossing {single_s * 1e3:.1f} ms (assemble {breakdown['assemble_s'] * 1e3:.1f}, "
         f"integrate {breakdown['integrate_s'] * 1e3:.1f} = {one['integrate_us_per_step']:.1f} us/step, "
         f"results {breakdown['results_s'] * 1e3:.1f})", quiet)
    count = flop_count(system.tables)
    useful = _useful_flops_of(count, sc, n_steps, system.tables)
    useful_per_step = None if useful is None else useful / n_steps
    batch = _batched(sc, sizes, count, system.tables, quiet)
    best_batch = max(batch, key=lambda r: r["crossings_per_s"])
    peak = measure_peak_gflops(512 if quick else PEAK_MATMUL_N)
    _log(f"bench: {count.step:.0f} flops per member-step; best {best_batch['gflops']:.2f} GFLOP/s of a measured "
         f"{peak:.1f} GFLOP/s matmul peak ({best_batch['gflops'] / peak:.1%})", quiet)

    process = _processes(sc, max(sizes), workers, quiet) if workers and int(workers) > 1 else None
    ref = (_reference(system, _dafs(res.effects), single_s, rtol, reference_steps, quiet) if reference
           else {"reference_s": None, "reference_nfev": None, "speedup_vs_reference": None, "reference_steps": None,
                 "daf_rel_diff_vs_reference": None})
    default_kw = dict(batch_size=4, converged_divisor=2, repeats=1) if quick else {}
    default_law = {"plate": default_law_case(path, overrides, quiet=quiet, **default_kw)}
    beam_case = None
    if beam and not quick:
        beam_path = scenario_path(BEAM_SCENARIO)
        beam_case = _beam_case(beam_path, sizes, quiet)
        default_law["beam"] = default_law_case(beam_path, quiet=quiet)

    out = {
        "scenario": str(path), "scenario_name": sc.name, "quick": bool(quick),
        "n_steps": n_steps, "sim_time_s": float(n_steps * sc.dt_s),
        "n_wheels": system.n_wheels, "n_vehicle_dofs": system.layout.n_vehicle_dof,
        "n_modes": system.layout.n_modes, "residual_rank": int(system.tables.bridge.psi.shape[2]),
        "crossings_per_s": best_batch["crossings_per_s"], "crossings_per_s_batch_size": best_batch["batch_size"],
        "single_crossing_s": single_s, "single_breakdown_s": breakdown,
        "integrate_us_per_step": one["integrate_us_per_step"], "batch": batch,
        "batch64_member_cost_ratio": _scaling(batch),
        "flops_per_member_step": count.step, "gflops_best": best_batch["gflops"], "peak_gflops_matmul": peak,
        "useful_flops_per_member_step": useful_per_step, "useful_gflops_best": best_batch["useful_gflops"],
        "process": process, "reference_rtol": rtol if reference else None, **ref,
        "speedup_vs_reference_integration_only": (
            ref["reference_s"] / (breakdown["integrate_s"] * ref["reference_steps"] / n_steps))
        if ref["reference_s"] else None,
        "daf_max": res.daf_max, "bridge_build_s": bridge_s, "warmup_s": warmup_s, "beam": beam_case,
        "default_law": default_law,
        "numba_threads": int(numba.get_num_threads()), "cpu_count": os.cpu_count(),
        "targets": TARGETS, "total_wall_s": time.perf_counter() - t_all,
        "host_steal_share": steal_share(ticks0, cpu_ticks()),
    }
    out["targets_met"] = _targets_met(out)
    return out


def _processes(sc, n: int, workers: int, quiet: bool) -> dict:
    """Throughput of ``workers`` local worker processes on ``n`` crossings."""
    from .executors import ProcessExecutor

    members = batch_members(sc, n, seed=n)
    with ProcessExecutor(workers=int(workers)) as ex:
        ex.map(members[: int(workers)])                       # start the workers, warm them up
        t0 = time.perf_counter()
        ex.map(members)
        wall = time.perf_counter() - t0
    _log(f"bench: {workers} worker processes, {n} crossings: {wall:.2f} s, {n / wall:.1f} crossings/s", quiet)
    return {"workers": int(workers), "batch_size": n, "wall_s": wall, "crossings_per_s": n / wall}


def _targets_met(out: dict) -> dict:
    def at_least(value, key):
        return bool(value is not None and value >= TARGETS[key])

    def at_most(value, key):
        return bool(value is not None and value <= TARGETS[key])

    beam = out.get("beam") or {}
    return {
        "crossings_per_s": at_least(out["crossings_per_s"], "crossings_per_s"),
        "single_crossing_s": at_most(out["single_crossing_s"], "single_crossing_s"),
        "speedup_vs_reference": at_least(out["speedup_vs_reference"], "speedup_vs_reference"),
        "daf_rel_diff_vs_reference": at_most(out["daf_rel_diff_vs_reference"], "daf_rel_diff_vs_reference"),
        "batch64_member_cost_ratio": at_least(out["batch64_member_cost_ratio"], "batch64_member_cost_ratio"),
        "beam_cold_crossing_s": at_most(beam.get("cold_crossing_s"), "beam_cold_crossing_s"),
        "beam_crossings_per_s": at_least(beam.get("crossings_per_s"), "beam_crossings_per_s"),
    }


def print_bench(out: dict, file=sys.stdout) -> None:
    met = out["targets_met"]
    T = TARGETS
    flag = lambda k: "ok" if met[k] else "short"  # noqa: E731
    print(f"benchmark {out['scenario_name']} ({out['n_steps']} steps, {out['n_wheels']} wheels, "
          f"{out['n_vehicle_dofs']} vehicle DOFs, {out['n_modes']} modes, residual rank {out['residual_rank']})",
          file=file)
    b = out["single_breakdown_s"]
    print(f"  single crossing      {out['single_crossing_s'] * 1e3:9.1f} ms   (target <= {T['single_crossing_s'] * 1e3:g} ms: "
          f"{flag('single_crossing_s')}); assemble {b['assemble_s'] * 1e3:.1f} ms, integrate "
          f"{b['integrate_s'] * 1e3:.1f} ms ({out['integrate_us_per_step']:.1f} us/step), "
          f"results {b['results_s'] * 1e3:.1f} ms", file=file)
    for r in out["batch"]:
        print(f"  batch {r['batch_size']:4d}           {r['crossings_per_s']:9.1f} crossings/s ({r['wall_s']:.2f} s, "
              f"{r['ns_per_member_step']:.0f} ns/member-step, {r['gflops']:.2f} GFLOP/s)", file=file)
    print(f"  best throughput      {out['crossings_per_s']:9.1f} crossings/s (target >= {T['crossings_per_s']:g}: "
          f"{flag('crossings_per_s')})", file=file)
    if out["batch64_member_cost_ratio"] is not None:
        print(f"  batch scaling        {out['batch64_member_cost_ratio']:9.2f} x cheaper per member than batch 1 "
              f"(target >= {T['batch64_member_cost_ratio']:g}: {flag('batch64_member_cost_ratio')})", file=file)
    print(f"  formulation          {out['flops_per_member_step']:9.0f} flops per member-step; "
          f"{out['gflops_best']:.2f} GFLOP/s = {out['gflops_best'] / out['peak_gflops_matmul']:.1%} of the "
          f"measured matmul peak {out['peak_gflops_matmul']:.1f} GFLOP/s", file=file)
    if out.get("useful_gflops_best") is not None:
        print(f"  useful work          {out['useful_flops_per_member_step']:9.0f} flops per member-step (each "
              f"member's own wheels on the deck, bridge-only tail); {out['useful_gflops_best']:.2f} GFLOP/s = "
              f"{out['useful_gflops_best'] / out['peak_gflops_matmul']:.1%} of the peak", file=file)
    if out.get("process"):
        p = out["process"]
        print(f"  {p['workers']} processes          {p['crossings_per_s']:9.1f} crossings/s", file=file)
    if out["reference_s"] is not None:
        print(f"  solve_ivp reference  {out['reference_s']:9.2f} s    speedup {out['speedup_vs_reference']:.1f}x "
              f"(target >= {T['speedup_vs_reference']:g}x: {flag('speedup_vs_reference')})", file=file)
        d = out["daf_rel_diff_vs_reference"]
        print(f"  DAF difference       {'-' if d is None else format(d, '9.2e')}    (target <= 0.5 %: "
              f"{flag('daf_rel_diff_vs_reference')})", file=file)
    if out.get("beam"):
        bm = out["beam"]
        print(f"  beam two-truck       cold crossing {bm['cold_crossing_s'] * 1e3:.1f} ms (target <= "
              f"{T['beam_cold_crossing_s'] * 1e3:g} ms: {flag('beam_cold_crossing_s')}); "
              f"{bm['crossings_per_s']:.1f} crossings/s batched (target >= {T['beam_crossings_per_s']:g}: "
              f"{flag('beam_crossings_per_s')})", file=file)
    for case, d in (out.get("default_law") or {}).items():
        print(f"  defaults ({case})      {d['friction']} friction, dt {d['dt_s'] * 1e3:.3g} ms ({d['dt_limited_by']}): "
              f"single {d['single_crossing_s'] * 1e3:.1f} ms, batch {d['batch_size']} {d['crossings_per_s']:.1f} "
              f"crossings/s, error {max(d['daf_error'], d['peak_error']):.1e}", file=file)
    steal = out.get("host_steal_share")
    print(f"  total {out['total_wall_s']:.1f} s" + ("" if steal is None else
          f"; the hypervisor took {steal:.0%} of the CPUs' time for other guests meanwhile"
          + (" (timings slowed by the neighbours)" if steal > QUIET_STEAL_SHARE else "")), file=file)


# ================================================================ work-precision
WP_DTS_S = (0.0625e-3, 0.125e-3, 0.25e-3, 0.5e-3, 0.75e-3, 1e-3, 1.5e-3, 2e-3, 3e-3, 4e-3, 5e-3)
"""Fixed steps (s) of the vbi_env curve of ``vbi bench --work-precision``: down to 0.0625 ms so
that its errors reach solve_ivp's loosest tolerance (the ``"smooth"`` law's stiffness keeps
solve_ivp below 3e-5 on the bench even at rtol 1e-3)."""
WP_AUTO_RTOLS = (1e-2, 1e-3, 1e-4)
"""Tolerances of the ``solver.dt = "auto"`` points."""
WP_IVP_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
"""Tolerances of the solve_ivp curve (atol = rtol * 1e-3)."""
WP_QUICK = {"dts_s": (1e-3, 2e-3, 4e-3), "auto_rtols": (1e-3,), "ivp_rtols": (1e-3, 1e-5), "converged_dt_s": 2.5e-4}
#: Friction laws the solve_ivp reference integrates (its right-hand side is the fast path's).
REFERENCE_FRICTIONS = ("smooth", "none")


class PrecisionPoint(NamedTuple):
    """One run of a work-precision curve: its setting, CPU cost and errors."""

    solver: str                 # "vbi_env" | "vbi_env auto" | "solve_ivp"
    setting: float              # dt (s) or rtol
    dt_s: float | None          # the step (vbi_env) or None (solve_ivp)
    cpu_s: float                # CPU seconds of the crossing
    daf_error: float            # max over effects of |DAF / DAF_converged - 1|
    peak_error: float           # same for the peak
    nfev: int | None = None     # right-hand-side evaluations (solve_ivp)


def max_rel_error(values, converged) -> float:
    """max_i |values_i / converged_i - 1| over the effects where both exist."""
    a = np.array([np.nan if v is None else v for v in values], float)
    b = np.array([np.nan if v is None else v for v in converged], float)
    ok = np.isfinite(a) & np.isfinite(b) & (np.abs(b) > 0)
    return float(np.max(np.abs(a[ok] / b[ok] - 1.0))) if ok.any() else float("nan")


def _errors(effects, converged) -> tuple[float, float]:
    return (max_rel_error([e["daf"] for e in effects], [e["daf"] for e in converged]),
            max_rel_error([e["peak"] for e in effects], [e["peak"] for e in converged]))


def _cpu(f, repeats: int = 1):
    """(best CPU seconds of ``repeats`` calls of ``f``, its last value)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.process_time()
        out = f()
        best = min(best, time.process_time() - t0)
    return best, out


def pareto(costs, errors) -> tuple[np.ndarray, np.ndarray]:
    """The points no other point beats in both cost and error, by increasing cost
    (error then strictly decreasing); NaN errors dropped."""
    c, e = np.asarray(costs, float), np.asarray(errors, float)
    ok = np.isfinite(c) & np.isfinite(e) & (e > 0)
    order = np.argsort(c[ok], kind="stable")
    cs, es = c[ok][order], e[ok][order]
    keep, best = [], np.inf
    for i in range(cs.size):
        if es[i] < best:
            keep.append(i)
            best = es[i]
    return cs[keep], es[keep]


def cost_at_error(costs, errors, at_error) -> np.ndarray:
    """Cost of a work-precision curve at errors ``at_error``, interpolated in
    log-log on its Pareto front (NaN outside the errors it reaches)."""
    c, e = pareto(costs, errors)
    at = np.atleast_1d(np.asarray(at_error, float))
    if c.size < 2:
        return np.where(np.isin(at, e), c[0] if c.size else np.nan, np.nan)
    le, lc = np.log(e[::-1]), np.log(c[::-1])           # error increasing
    la = np.log(at)
    out = np.exp(np.interp(la, le, lc))
    return np.where((la >= le[0]) & (la <= le[-1]), out, np.nan)


def equal_error_ratio(fast: list, slow: list, metric: str = "daf_error", n: int = 25) -> dict | None:
    """Cost of ``slow`` over cost of ``fast`` at equal error, over the error range
    both curves reach (``n`` log-spaced errors): ``{min, median, max, error_range}``;
    None when the ranges do not overlap."""
    ef, es = (pareto([p.cpu_s for p in pts], [getattr(p, metric) for p in pts])[1] for pts in (fast, slow))
    if ef.size == 0 or es.size == 0:
        return None
    lo, hi = max(ef.min(), es.min()), min(ef.max(), es.max())
    if not lo <= hi:
        return None
    grid = np.geomspace(lo, hi, n) if hi > lo else np.array([lo])
    ratio = (cost_at_error([p.cpu_s for p in slow], [getattr(p, metric) for p in slow], grid)
             / cost_at_error([p.cpu_s for p in fast], [getattr(p, metric) for p in fast], grid))
    ratio = ratio[np.isfinite(ratio)]
    if ratio.size == 0:
        return None
    return {"min": float(ratio.min()), "median": float(np.median(ratio)), "max": float(ratio.max()),
            "error_range": [float(lo), float(hi)]}


def reference_law(friction: str, requested: str | None) -> tuple[str, str]:
    """The friction law both solvers run and why: ``requested`` if given, else the
    scenario's when solve_ivp can integrate it, else the tanh law ``"smooth"``."""
    from .errors import ScenarioError

    if requested is not None:
        if requested not in REFERENCE_FRICTIONS:
            raise ScenarioError(f"--friction {requested!r}: expected one of {', '.join(REFERENCE_FRICTIONS)}")
        return requested, f"friction = {requested!r} (asked for)"
    if friction in REFERENCE_FRICTIONS:
        return friction, f"friction = {friction!r} (the scenario's)"
    return "smooth", (f"friction = 'smooth' (tanh law): solve_ivp cannot integrate the scenario's "
                      f"{friction!r} law, whose step is not a right-hand side")


def run_work_precision(scenario=None, *, quick: bool = False, dts_s=None, auto_rtols=None, ivp_rtols=None,
                       converged_dt_s: float | None = None, friction: str | None = None,
                       overrides: dict | None = None, plot=None, quiet: bool = False) -> dict:
    """Work-precision diagram of one crossing: vbi_env against solve_ivp.

    Both solvers integrate the same model in float64 (same tables, the same
    right-hand side with the same residual iterations, one friction law that
    solve_ivp can integrate: :func:`reference_law`).  vbi_env runs at the fixed
    steps ``dts_s`` and at ``solver.dt = "auto"`` for ``auto_rtols``; solve_ivp
    (DOP853, atol = rtol 1e-3) at ``ivp_rtols``, its extremes taken from its
    dense output on the converged run's grid.  Errors are the max over effects
    of the relative DAF and peak errors against vbi_env at ``converged_dt_s``
    (default: the smallest step / 8, at least the 10 us floor of ``solver.dt``); cost is CPU seconds per crossing, for
    both solvers assembly + integration + results (bridge prebuilt, kernels
    compiled; vbi_env best of 3, solve_ivp one run).

    Returns the ``vbi bench --work-precision --json`` dict:

    ``scenario``, ``friction`` (the law run) and ``friction_note`` (why);
    ``converged_dt_s``; ``converged_floor`` (``{daf_error, peak_error}`` of the
    converged run against one at twice its step: how far down errors mean
    anything); ``points`` (list of ``{solver, setting, dt_s, cpu_s,
    daf_error, peak_error, nfev}``, ``solver`` one of ``"vbi_env"``,
    ``"vbi_env auto"``, ``"solve_ivp"``; ``setting`` the step in s or the
    rtol); ``skipped`` (``{solver, setting, reason}`` of runs that could not
    run, e.g. a step beyond the friction law's stability); ``ratio_daf`` and
    ``ratio_peak`` (solve_ivp's cost over vbi_env's at equal error,
    ``{min, median, max, error_range}``, or None when the curves share no
    error range); ``plot`` (the figure's path or None).
    """
    import dataclasses

    from .bridge import build_bridge
    from .errors import ScenarioError
    from .scenario import load_scenario, with_overrides
    from .simulation import assemble, collect_results, run_system, simulate
    from .solver.reference import integrate_reference

    path = pathlib.Path(scenario) if scenario else default_scenario_path()
    overrides = dict(overrides or {})
    settings = WP_QUICK if quick else {}
    if quick:
        overrides.setdefault("road.approach_length", 5.0)
        overrides.setdefault("free_vibration", 0.2)
    base = load_scenario(path, overrides or None)
    law, note = reference_law(base.friction, friction)
    base = with_overrides(base, {"solver.friction": law})
    dts = tuple(dts_s or settings.get("dts_s", WP_DTS_S))
    autos = tuple(auto_rtols if auto_rtols is not None else settings.get("auto_rtols", WP_AUTO_RTOLS))
    ivps = tuple(ivp_rtols or settings.get("ivp_rtols", WP_IVP_RTOLS))
    from .schema import MIN_DT_S

    conv_dt = float(converged_dt_s or settings.get("converged_dt_s", max(min(dts) / 8, MIN_DT_S)))
    bridge = build_bridge(base.bridge, base.base_dir)

    def crossing(sc):
        system = assemble([sc], bridge=bridge)
        monitor, _ = run_system(system)
        return collect_results([sc], system, monitor, 0.0, None)[0]

    conv_sc = with_overrides(base, {"solver.dt": conv_dt})
    simulate(conv_sc, record_history=False, bridge=bridge)                      # compile / load the kernels
    conv_s, converged = _cpu(lambda: crossing(conv_sc))
    half = crossing(with_overrides(base, {"solver.dt": 2 * conv_dt}))
    floor = dict(zip(("daf_error", "peak_error"), _errors(half.effects, converged.effects)))
    _log(f"work-precision: {base.name}, {note}; converged run dt = {conv_dt * 1e3:g} ms ({conv_s:.2f} s CPU), "
         f"its own error ~ {floor['daf_error']:.1e} (DAF)", quiet)

    points, skipped = [], []
    runs = [("vbi_env", dt, {"solver.dt": dt}) for dt in dts]
    runs += [("vbi_env auto", r, {"solver.dt": "auto", "solver.rtol": r}) for r in autos]
    for name, setting, ov in runs:
        try:
            sc = with_overrides(base, ov)
            crossing(sc)                                                       # warm: tables, caches
            cpu, res = _cpu(lambda: crossing(sc), repeats=3)
        except ScenarioError as exc:
            skipped.append({"solver": name, "setting": setting, "reason": str(exc)})
            _log(f"work-precision: {name} {setting:g}: skipped ({exc})", quiet)
            continue
        points.append(PrecisionPoint(name, float(setting), float(sc.dt_s), cpu, *_errors(res.effects, converged.effects)))
        _log(f"work-precision: {name:12s} {setting:8.2g}: dt {sc.dt_s * 1e3:6.3f} ms, {cpu * 1e3:8.1f} ms CPU, "
             f"DAF error {points[-1].daf_error:.2e}, peak error {points[-1].peak_error:.2e}", quiet)

    def reference(rtol):
        system = assemble([conv_sc], bridge=bridge)
        mon = integrate_reference(system, 0, rtol=rtol, atol=rtol * 1e-3, n_iter=conv_sc.n_iter, full_rank=False)
        return collect_results([conv_sc], system, mon, 0.0, None)[0], mon.reference_nfev

    warm = assemble([conv_sc], bridge=bridge)                                 # compile the reference's kernels
    integrate_reference(dataclasses.replace(warm, n_steps=np.minimum(warm.n_steps, 4)), 0, rtol=1e-3, full_rank=False)
    for r in ivps:
        cpu, (res, nfev) = _cpu(lambda: reference(r))
        points.append(PrecisionPoint("solve_ivp", float(r), None, cpu, *_errors(res.effects, converged.effects),
                                     int(nfev)))
        _log(f"work-precision: solve_ivp    {r:8.0e}: {cpu:8.2f} s CPU, {nfev} evaluations, "
             f"DAF error {points[-1].daf_error:.2e}, peak error {points[-1].peak_error:.2e}", quiet)

    fast = [p for p in points if p.solver.startswith("vbi_env")]
    slow = [p for p in points if p.solver == "solve_ivp"]
    out = {"scenario": str(path), "scenario_name": base.name, "friction": law, "friction_note": note,
           "converged_dt_s": conv_dt, "converged_cpu_s": conv_s, "converged_floor": floor,
           "points": [p._asdict() for p in points], "skipped": skipped,
           "ratio_daf": equal_error_ratio(fast, slow, "daf_error"),
           "ratio_peak": equal_error_ratio(fast, slow, "peak_error"), "plot": None}
    if plot:
        out["plot"] = str(plot_work_precision(out, plot))
    return out


def plot_work_precision(out: dict, path) -> pathlib.Path:
    """Log-log work-precision figure of :func:`run_work_precision`'s dict: error
    (DAF solid, peak dashed) against CPU seconds per crossing, one colour per solver."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = pathlib.Path(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colours = {"vbi_env": "C0", "solve_ivp": "C3", "vbi_env auto": "C2"}
    for solver, colour in colours.items():
        pts = sorted((p for p in out["points"] if p["solver"] == solver), key=lambda p: p["cpu_s"])
        if not pts:
            continue
        cost = [p["cpu_s"] for p in pts]
        auto = solver == "vbi_env auto"
        style = dict(color=colour, marker="*" if auto else "o", ms=10 if auto else 5)
        ax.loglog(cost, [p["daf_error"] for p in pts], ls="none" if auto else "-", label=f"{solver}: DAF", **style)
        ax.loglog(cost, [p["peak_error"] for p in pts], ls="none" if auto else "--", mfc="none",
                  label=f"{solver}: peak", **style)
    floor = out["converged_floor"]["daf_error"]
    if np.isfinite(floor) and floor > 0:
        ax.axhline(floor, color="0.6", lw=0.8, ls=":", label="converged run's own error")
    ax.set_xlabel("CPU seconds per crossing")
    ax.set_ylabel("max relative error over effects")
    ax.set_title(f"{out['scenario_name']}: friction = {out['friction']}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def print_work_precision(out: dict, file=sys.stdout) -> None:
    """The work-precision table of :func:`run_work_precision`'s dict."""
    print(f"work-precision {out['scenario_name']}: {out['friction_note']}; converged dt "
          f"{out['converged_dt_s'] * 1e3:g} ms (its own DAF error ~ {out['converged_floor']['daf_error']:.1e})", file=file)
    print(f"  {'solver':13s} {'setting':>9s} {'dt (ms)':>8s} {'CPU (s)':>9s} {'DAF err':>9s} {'peak err':>9s}", file=file)
    for p in out["points"]:
        dt = "-" if p["dt_s"] is None else f"{p['dt_s'] * 1e3:.3f}"
        print(f"  {p['solver']:13s} {p['setting']:9.2g} {dt:>8s} {p['cpu_s']:9.4f} {p['daf_error']:9.2e} "
              f"{p['peak_error']:9.2e}", file=file)
    for s in out["skipped"]:
        print(f"  {s['solver']:13s} {s['setting']:9.2g} skipped: {s['reason']}", file=file)
    for key, metric in (("ratio_daf", "DAF"), ("ratio_peak", "peak")):
        r = out[key]
        if r is None:
            print(f"  {metric}: the curves share no error range", file=file)
        else:
            print(f"  solve_ivp / vbi_env cost at equal {metric} error ({r['error_range'][0]:.1e} .. "
                  f"{r['error_range'][1]:.1e}): {r['min']:.0f}x .. {r['max']:.0f}x (median {r['median']:.0f}x)", file=file)
    if out["plot"]:
        print(f"  plot: {out['plot']}", file=file)


#: Batch sizes of ``vbi bench --backend cuda`` (``--quick``: a smoke run that the simulator can take).
CUDA_BATCH_SIZES = (1024, 4096, 16384, 65536)
QUICK_CUDA_BATCH_SIZES = (4,)
#: Batch of the CPU run beside it, and how many of the GPU's members are compared with the CPU's.
CUDA_CPU_BATCH = 256


def run_backend_bench(scenario: str | os.PathLike | None = None, *, backend: str = "cuda", quick: bool = False,
                      batch_sizes=None, cpu_batch: int | None = None, quiet: bool = False,
                      overrides: dict | None = None) -> dict:
    """Batched throughput on ``backend`` beside the CPU kernels, in one run;
    returns the ``vbi bench --backend cuda --json`` dict.

    The CPU runs ``cpu_batch`` members (default :data:`CUDA_CPU_BATCH`), the
    backend the first warm-up batch and then each of ``batch_sizes``
    (default :data:`CUDA_BATCH_SIZES`); the members are those of
    :func:`batch_members` (seeded by the batch size), so the first
    ``cpu_batch`` members of the CPU's batch are rerun on the backend and
    compared, effect by effect (largest relative difference of the dynamic
    extremes and DAFs).  Walls are :func:`vbi_env.simulate_batch` calls:
    assembly, transfers, integration and results.
    """
    from .scenario import load_scenario
    from .simulation import simulate_batch
    from .solver.fixed_step import check_backend

    check_backend(backend, available=True)
    path = scenario_path(scenario) if scenario else default_scenario_path()
    overrides = dict(overrides or {})
    if quick:
        overrides.setdefault("road.approach_length", 5.0)
        overrides.setdefault("free_vibration", 0.2)
    sc = load_scenario(path, overrides or None)
    sizes = tuple(batch_sizes or (QUICK_CUDA_BATCH_SIZES if quick else CUDA_BATCH_SIZES))
    n_cpu = int(cpu_batch or (min(sizes) if quick else CUDA_CPU_BATCH))
    t_all = time.perf_counter()
    bridges: dict = {}
    warm = batch_members(sc, 2, seed=0)
    simulate_batch([sc], bridges=bridges)                    # the bridge built, the CPU's lone-member kernels ...
    simulate_batch(warm, bridges=bridges)                    # ... and its block kernels warm
    t0 = time.perf_counter()
    simulate_batch(warm, bridges=bridges, backend=backend)   # the backend's kernel compiled (or loaded)
    first_s = time.perf_counter() - t0
    _log(f"bench: {backend} ({_device_name(backend)}): first call (kernel compile) {first_s:.2f} s", quiet)
    cpu_members = batch_members(sc, n_cpu, seed=n_cpu)
    t0 = time.perf_counter()
    cpu_out = simulate_batch(cpu_members, bridges=bridges)
    cpu_wall = time.perf_counter() - t0
    _log(f"bench: cpu, batch {n_cpu}: {cpu_wall:.2f} s, {n_cpu / cpu_wall:.1f} crossings/s", quiet)
    dev_out = simulate_batch(cpu_members, bridges=bridges, backend=backend)
    diff = max(_result_rel_diff(a, b) for a, b in zip(cpu_out, dev_out))
    _log(f"bench: {backend}, the same {n_cpu} crossings: largest relative difference from the cpu {diff:.1e}", quiet)
    rows = []
    for n in sizes:
        members = batch_members(sc, n, seed=n)
        t0 = time.perf_counter()
        out = simulate_batch(members, bridges=bridges, backend=backend)
        wall = time.perf_counter() - t0
        steps = int(sum(r.n_steps for r in out))
        rows.append({"batch_size": n, "wall_s": wall, "crossings_per_s": n / wall,
                     "ns_per_member_step": wall / steps * 1e9})
        _log(f"bench: {backend}, batch {n:6d}: {wall:7.2f} s, {n / wall:9.1f} crossings/s", quiet)
    best = max(rows, key=lambda r: r["crossings_per_s"])
    cpu_rate = n_cpu / cpu_wall
    return {"scenario": str(path), "scenario_name": sc.name, "quick": bool(quick), "backend": backend,
            "device": _device_name(backend), "float": "float64",
            "cpu": {"batch_size": n_cpu, "wall_s": cpu_wall, "crossings_per_s": cpu_rate,
                    "cpu_count": os.cpu_count(), "numba_threads": _numba_threads()},
            "first_call_s": first_s, "max_rel_diff_vs_cpu": diff, "batch": rows,
            "crossings_per_s": best["crossings_per_s"], "crossings_per_s_batch_size": best["batch_size"],
            "speedup_vs_cpu": best["crossings_per_s"] / cpu_rate, "total_wall_s": time.perf_counter() - t_all}


def _numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _device_name(backend: str) -> str:
    if backend != "cuda":
        return "cpu"
    from numba import config, cuda

    if config.ENABLE_CUDASIM:
        return "numba-cuda simulator"
    name = cuda.get_current_device().name
    return name.decode() if isinstance(name, bytes) else str(name)


def _result_rel_diff(a, b) -> float:
    """Largest relative difference between two results of one crossing: every
    effect's static and dynamic extremes, DAF and peak, and the wheel-force extremes."""
    def rel(x, y):
        if x is None or y is None:
            return 0.0 if x is y else float("inf")
        scale = max(abs(x), abs(y))
        return 0.0 if scale == 0.0 else abs(x - y) / scale

    worst = max(rel(a.wheel_force_max_N, b.wheel_force_max_N), rel(a.wheel_force_min_N, b.wheel_force_min_N))
    for ea, eb in zip(a.effects, b.effects):
        for key in ("static_extreme", "dynamic_extreme", "daf", "peak"):
            worst = max(worst, rel(ea[key], eb[key]))
    return worst


def print_backend_bench(out: dict, file=sys.stdout) -> None:
    cpu = out["cpu"]
    print(f"benchmark {out['scenario_name']} on {out['backend']} ({out['device']}, {out['float']})", file=file)
    print(f"  cpu, batch {cpu['batch_size']:6d}       {cpu['crossings_per_s']:10.1f} crossings/s "
          f"({cpu['numba_threads']} threads)", file=file)
    for r in out["batch"]:
        print(f"  {out['backend']}, batch {r['batch_size']:6d}      {r['crossings_per_s']:10.1f} crossings/s "
              f"({r['wall_s']:.2f} s)", file=file)
    print(f"  best {out['crossings_per_s']:.1f} crossings/s = {out['speedup_vs_cpu']:.1f}x the cpu; largest relative "
          f"difference from the cpu results {out['max_rel_diff_vs_cpu']:.1e}", file=file)
