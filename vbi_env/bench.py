"""The performance benchmark (``vbi bench``).

One run measures, on the benchmark scenario (Scania + Goldhofer in opposite
directions, 3 modes + quasi-static correction, ISO 8608 class B, dt = 1 ms,
whole crossing + 1 s free vibration; default ``scenarios/asvej_bench.toml``, the plate Åsvej model):

* ``single_crossing_s`` - wall time of one :func:`vbi_env.simulate` call
  (assembly + RK4 integration + results, bridge prebuilt, numba compiled;
  best of ``repeats``), with the split in ``single_breakdown_s``,
* ``crossings_per_s`` - batched throughput of :func:`vbi_env.simulate_batch`
  (best over the batch sizes; every size in ``batch``), members differing in
  speeds and entry times,
* ``reference_s`` - the tight-tolerance ``solve_ivp`` reference
  (:func:`vbi_env.solver.reference.integrate_reference`, DOP853, rtol 1e-9)
  of the same crossing, ``speedup_vs_reference = reference_s / single_crossing_s``,
* ``daf_rel_diff_vs_reference`` - max over effects of |DAF_fast / DAF_ref - 1|.

Optionally (``workers``) the throughput of local worker processes
(:class:`vbi_env.executors.ProcessExecutor`) on the largest batch.
"""
from __future__ import annotations

import os
import pathlib
import sys
import time

import numpy as np

TARGETS = {"crossings_per_s": 1000.0, "single_crossing_s": 0.020, "speedup_vs_reference": 100.0,
           "daf_rel_diff_vs_reference": 0.005}
DEFAULT_SCENARIO = "scenarios/asvej_bench.toml"
BATCH_SIZES = (1, 16, 64, 256)
QUICK_BATCH_SIZES = (1, 4)


def default_scenario_path() -> pathlib.Path:
    """``scenarios/asvej_bench.toml`` from the working directory, else from the source checkout."""
    here = pathlib.Path(DEFAULT_SCENARIO)
    if here.exists():
        return here
    return pathlib.Path(__file__).resolve().parents[1] / DEFAULT_SCENARIO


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


def run_bench(scenario: str | os.PathLike | None = None, *, quick: bool = False, batch_sizes=None,
              repeats: int | None = None, reference: bool = True, rtol: float | None = None,
              workers: int | None = None, quiet: bool = False, overrides: dict | None = None,
              reference_steps: int | None = None) -> dict:
    """Run the benchmark; returns the ``vbi bench --json`` dict."""
    import numba

    from .bridge import build_bridge
    from .scenario import load_scenario
    from .simulation import assemble, collect_results, run_system, simulate, simulate_batch

    path = pathlib.Path(scenario) if scenario else default_scenario_path()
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

    t = time.perf_counter()
    bridge = build_bridge(sc.bridge, sc.base_dir)
    bridge_s = time.perf_counter() - t
    t = time.perf_counter()
    warm = simulate(sc, record_history=False, bridge=bridge)         # numba: load the cache / compile
    warmup_s = time.perf_counter() - t
    _log(f"bench: {sc.name}: {warm.n_steps} steps of {sc.dt_s * 1e3:g} ms ({warm.sim_time_s:.2f} s simulated), "
         f"bridge built in {bridge_s:.2f} s, warm-up {warmup_s:.2f} s", quiet)

    # ---- one crossing: end to end, and its parts
    single, parts = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        system = assemble([sc], bridge=bridge)
        t1 = time.perf_counter()
        monitor, _ = run_system(system)
        t2 = time.perf_counter()
        res = collect_results([sc], system, monitor, t2 - t0, None)[0]
        t3 = time.perf_counter()
        single.append(t3 - t0)
        parts.append((t1 - t0, t2 - t1, t3 - t2))
    best = int(np.argmin(single))
    single_s = single[best]
    n_steps = int(system.n_steps[0])
    breakdown = {"assemble_s": parts[best][0], "integrate_s": parts[best][1], "results_s": parts[best][2]}
    us_step = parts[best][1] / n_steps * 1e6
    _log(f"bench: single crossing {single_s * 1e3:.1f} ms (assemble {breakdown['assemble_s'] * 1e3:.1f}, "
         f"integrate {breakdown['integrate_s'] * 1e3:.1f} = {us_step:.1f} us/step, "
         f"results {breakdown['results_s'] * 1e3:.1f})", quiet)
    fast_daf = _dafs(res.effects)

    # ---- batched throughput
    batch = []
    bridges = {}
    simulate_batch([sc], bridges=bridges)            # prime the bridge cache of simulate_batch
    for n in sizes:
        members = batch_members(sc, n, seed=n)
        t0 = time.perf_counter()
        out = simulate_batch(members, bridges=bridges)
        wall = time.perf_counter() - t0
        steps = int(sum(r.n_steps for r in out))
        batch.append({"batch_size": n, "wall_s": wall, "crossings_per_s": n / wall,
                      "us_per_member_step": wall / steps * 1e6})
        _log(f"bench: batch {n:4d}: {wall:7.2f} s, {n / wall:8.1f} crossings/s", quiet)
    best_batch = max(batch, key=lambda r: r["crossings_per_s"])

    # ---- local worker processes (optional)
    process = None
    if workers and int(workers) > 1:
        from .executors import ProcessExecutor

        n = max(sizes)
        members = batch_members(sc, n, seed=n)
        with ProcessExecutor(workers=int(workers)) as ex:
            ex.map(members[: int(workers)])                       # start the workers, warm them up
            t0 = time.perf_counter()
            ex.map(members)
            wall = time.perf_counter() - t0
        process = {"workers": int(workers), "batch_size": n, "wall_s": wall, "crossings_per_s": n / wall}
        _log(f"bench: {workers} worker processes, {n} crossings: {wall:.2f} s, {n / wall:.1f} crossings/s", quiet)

    # ---- tight-tolerance reference
    ref_s = None
    daf_diff = None
    ref_nfev = None
    if reference:
        from .effects.daf import daf, signed_extremes
        from .solver.reference import integrate_reference

        import dataclasses

        ref_system = system
        fast_s = single_s
        if reference_steps and reference_steps < n_steps:
            ref_system = dataclasses.replace(system, n_steps=np.minimum(system.n_steps, int(reference_steps)))
            t0 = time.perf_counter()
            m_fast, _ = run_system(ref_system)
            fast_s = time.perf_counter() - t0
            st, dy = signed_extremes(m_fast.dyn_max, m_fast.dyn_min, m_fast.st_max, m_fast.st_min)
            fast_daf = daf(st, dy)[0]
        t0 = time.perf_counter()
        mon = integrate_reference(ref_system, 0, rtol=rtol, atol=rtol * 1e-3)
        ref_s = time.perf_counter() - t0
        ref_nfev = getattr(mon, "reference_nfev", None)
        st, dy = signed_extremes(mon.dyn_max, mon.dyn_min, mon.st_max, mon.st_min)
        ref_daf = daf(st, dy)[0]
        ok = np.isfinite(ref_daf) & np.isfinite(fast_daf)
        daf_diff = float(np.max(np.abs(fast_daf[ok] / ref_daf[ok] - 1.0))) if ok.any() else None
        _log(f"bench: solve_ivp reference (rtol {rtol:g}, {int(ref_system.n_steps[0])} steps) {ref_s:.2f} s, "
             f"{ref_nfev} evaluations; max |DAF/DAF_ref - 1| = "
             f"{'-' if daf_diff is None else format(daf_diff, '.2e')}", quiet)

    out = {
        "scenario": str(path),
        "scenario_name": sc.name,
        "quick": bool(quick),
        "n_steps": n_steps,
        "sim_time_s": float(n_steps * sc.dt_s),
        "n_wheels": system.n_wheels,
        "n_vehicle_dofs": system.layout.n_vehicle_dof,
        "n_modes": system.layout.n_modes,
        "crossings_per_s": best_batch["crossings_per_s"],
        "crossings_per_s_batch_size": best_batch["batch_size"],
        "single_crossing_s": single_s,
        "single_breakdown_s": breakdown,
        "integrate_us_per_step": us_step,
        "batch": batch,
        "process": process,
        "reference_s": ref_s,
        "reference_rtol": rtol if reference else None,
        "reference_nfev": ref_nfev,
        "reference_steps": int(min(reference_steps or n_steps, n_steps)) if reference else None,
        "speedup_vs_reference": (ref_s / fast_s) if ref_s else None,
        "speedup_vs_reference_integration_only": (
            ref_s / (breakdown["integrate_s"] * min(reference_steps or n_steps, n_steps) / n_steps)) if ref_s else None,
        "daf_rel_diff_vs_reference": daf_diff,
        "daf_max": res.daf_max,
        "bridge_build_s": bridge_s,
        "warmup_s": warmup_s,
        "numba_threads": int(numba.get_num_threads()),
        "cpu_count": os.cpu_count(),
        "targets": TARGETS,
        "total_wall_s": time.perf_counter() - t_all,
    }
    out["targets_met"] = {
        "crossings_per_s": out["crossings_per_s"] >= TARGETS["crossings_per_s"],
        "single_crossing_s": single_s <= TARGETS["single_crossing_s"],
        "speedup_vs_reference": bool(out["speedup_vs_reference"] and
                                     out["speedup_vs_reference"] >= TARGETS["speedup_vs_reference"]),
        "daf_rel_diff_vs_reference": bool(daf_diff is not None and daf_diff <= TARGETS["daf_rel_diff_vs_reference"]),
    }
    return out


def print_bench(out: dict, file=sys.stdout) -> None:
    met = out["targets_met"]
    flag = lambda k: "ok" if met[k] else "short"  # noqa: E731
    print(f"benchmark {out['scenario_name']} ({out['n_steps']} steps, {out['n_wheels']} wheels, "
          f"{out['n_vehicle_dofs']} vehicle DOFs, {out['n_modes']} modes)", file=file)
    b = out["single_breakdown_s"]
    print(f"  single crossing      {out['single_crossing_s'] * 1e3:9.1f} ms   (target <= 20 ms: {flag('single_crossing_s')}); "
          f"assemble {b['assemble_s'] * 1e3:.1f} ms, integrate {b['integrate_s'] * 1e3:.1f} ms "
          f"({out['integrate_us_per_step']:.1f} us/step), results {b['results_s'] * 1e3:.1f} ms", file=file)
    for r in out["batch"]:
        print(f"  batch {r['batch_size']:4d}           {r['crossings_per_s']:9.1f} crossings/s ({r['wall_s']:.2f} s)",
              file=file)
    print(f"  best throughput      {out['crossings_per_s']:9.1f} crossings/s (target >= 1000: "
          f"{flag('crossings_per_s')})", file=file)
    if out.get("process"):
        p = out["process"]
        print(f"  {p['workers']} processes          {p['crossings_per_s']:9.1f} crossings/s", file=file)
    if out["reference_s"] is not None:
        print(f"  solve_ivp reference  {out['reference_s']:9.2f} s    speedup {out['speedup_vs_reference']:.1f}x "
              f"(target >= 100x: {flag('speedup_vs_reference')})", file=file)
        d = out["daf_rel_diff_vs_reference"]
        print(f"  DAF difference       {'-' if d is None else format(d, '9.2e')}    (target <= 0.5 %: "
              f"{flag('daf_rel_diff_vs_reference')})", file=file)
    print(f"  total {out['total_wall_s']:.1f} s", file=file)
