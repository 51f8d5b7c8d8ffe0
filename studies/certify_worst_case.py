"""A certified open-loop worst case.

1. Screen ~10^6 combinations (speed levels x speed levels x entry offsets)
   by superposition of single-vehicle histories (one run per level), for
   the ``peak`` and ``daf`` objectives at once (coarse pass every 10 solver
   steps, the best 2000 re-screened at full resolution).
2. Run the best 50 distinct candidates (local maxima of the screened
   landscape) coupled.
3. Refine the best 3 coupled candidates with a batched compass search on
   coupled runs (steps halved from half a grid cell down to 1/64 of one);
   the optimum is certified when the last halvings change it by < 0.2 %.

Writes ``logs/certify/seed<seed>/`` (``summary.json``, ``candidates_<obj>.json``,
``refinement_<obj>.json``, ``screened.npz``) and the landscape figures
``docs/figures/landscape_peak.png`` / ``docs/figures/landscape_daf.png`` (``--figure-prefix``) with the
summary next to them (``docs/figures/landscape_certify.json``).

    python studies/certify_worst_case.py --seed 0
    python studies/certify_worst_case.py --scenario asvej_scania_goldhofer \
        --out logs/certify_plate --figure-prefix landscape_plate_
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from _figures import FIGURES, save_figure, save_results  # noqa: E402

from vbi_env.search.screen import (fine_landscape, grid_params, pattern_refine, screen_all,  # noqa: E402
                                   grid_spacing, screen_grid, single_histories, top_local_maxima)
from vbi_env.search.space import SearchSpace, evaluate_params, prepare_base  # noqa: E402

OBJECTIVES = ("peak", "daf")
#: Certified when the last refinement rounds change the optimum by less than this (relative).
TOLERANCE = 0.002


def coupled(base, space, X, objective, backend="cpu"):
    """Objective of coupled runs of the rows of X (the base scenario's
    objective set to ``objective``) on ``backend``."""
    from vbi_env.scenario import with_overrides

    sc = with_overrides(base, {"search.objective": objective})
    sp = SearchSpace.from_scenario(sc)
    infos, _ = evaluate_params(sc, sp, X, backend=backend)
    return np.array([i["objective"] for i in infos]), infos


def certify_objective(base, space, screened, objective, n_candidates, n_refine, max_evals, log, backend="cpu"):
    grid = screened.grid
    t0 = time.perf_counter()
    fine = fine_landscape(base, space, screened, objective)
    cand = top_local_maxima(fine, n_candidates)
    X = np.stack([grid_params(space, base, grid, tuple(i)) for i in cand])
    f_cpl, infos = coupled(base, space, X, objective, backend)
    f_scr = fine[tuple(cand.T)]
    candidates = [{"params": dict(zip(space.keys, map(float, x))), "screened": float(s), "coupled": float(c),
                   "rel_error": float((s - c) / c), "lift_off": i["lift_off"]}
                  for x, s, c, i in zip(X, f_scr, f_cpl, infos)]
    log(f"{objective}: {len(cand)} candidates coupled, best {f_cpl.max():.5f} "
        f"(screen error median {np.median(np.abs(f_scr - f_cpl) / f_cpl):.4f}, max {np.max(np.abs(f_scr - f_cpl) / f_cpl):.4f})")
    cells = grid_spacing(grid, space, base)
    refinements = []
    evals = len(cand)
    for r in np.argsort(-f_cpl)[:n_refine]:
        x, f, hist = pattern_refine(lambda Xr: coupled(base, space, Xr, objective, backend)[0], X[r], f_cpl[r], space.low,
                                    space.high, cells / 2, cells / 64, max_evals)
        evals += hist[-1]["evals"] if hist else 0
        refinements.append({"start": X[r].tolist(), "start_objective": float(f_cpl[r]), "best": x.tolist(),
                            "best_objective": f, "history": hist})
        log(f"{objective}: refined {f_cpl[r]:.5f} -> {f:.5f} at {np.round(x, 4).tolist()} ({len(hist)} rounds)")
    best = max(refinements, key=lambda d: d["best_objective"])
    hist = best["history"]
    last = [h["best"] for h in hist[-4:]] if len(hist) >= 4 else [best["start_objective"]] + [h["best"] for h in hist]
    change = (last[-1] - last[0]) / last[-1]
    # how much of the grid could still hide a better crossing, if the screen underestimated it by as much as
    # the worst underestimate seen on the coupled candidates
    under = max(0.0, float(np.max((f_cpl - f_scr) / f_cpl)))
    coarse = screened.objectives[objective]
    unresolved = int(np.sum(coarse >= best["best_objective"] * (1.0 - under)))
    margin = verify_margin(base, space, grid, coarse, best["best_objective"] * (1.0 - under), X, objective,
                           backend=backend)
    evals += margin["coupled"]
    log(f"{objective}: {unresolved} grid points within the worst underestimate ({100 * under:.2f} %), "
        f"{margin['coupled']} of them > 2 cells from a coupled candidate run coupled: best {margin['best']:.5f}")
    return {"margin_check": margin,"objective": objective, "optimum": best["best_objective"], "params": dict(zip(space.keys, best["best"])),
            "max_screen_underestimate": under, "grid_points_within_it": unresolved,
            "best_screened": float(np.max(fine)), "best_coupled_candidate": float(f_cpl.max()),
            "change_last_rounds": float(change), "certified": bool(change < TOLERANCE),
            "coupled_crossings": int(evals), "wall_s": time.perf_counter() - t0}, candidates, refinements


def verify_margin(base, space, grid, coarse, threshold, X_done, objective, cells_away: float = 2.0,
                  backend: str = "cpu") -> dict:
    """Run coupled every grid point whose screened value reaches ``threshold``
    and that lies more than ``cells_away`` grid cells (Chebyshev) from every
    row of ``X_done`` (the coupled candidates); returns ``{coupled, best, params}``."""
    idx = np.argwhere(coarse >= threshold)
    pts = np.stack([grid_params(space, base, grid, tuple(i)) for i in idx]) if len(idx) else np.zeros((0, space.dim))
    cell = grid_spacing(grid, space, base)
    far = np.min(np.max(np.abs(pts[:, None, :] - X_done[None]) / cell, axis=2), axis=1) > cells_away \
        if len(pts) else np.zeros(0, bool)
    if not far.any():
        return {"coupled": 0, "best": float("-inf"), "params": None}
    f, _ = coupled(base, space, pts[far], objective, backend)
    return {"coupled": int(far.sum()), "best": float(f.max()), "params": pts[far][int(np.argmax(f))].tolist()}


def plot_landscape(screened, objective, optimum, path):
    """Four panels of the screened landscape (offset x speed): the max over
    the other speed, and the slice through the certified optimum."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = screened.grid
    F = screened.objectives[objective][:, :, 0, :]              # (S0, S1, O): vehicle 0's entry fixed
    s0, s1, off = g.speeds_kmh[0], g.speeds_kmh[1], g.entries_s[1]
    x_opt = list(optimum["params"].values())
    i0 = int(np.argmin(np.abs(s0 - x_opt[0])))
    i1 = int(np.argmin(np.abs(s1 - x_opt[1])))
    panels = [(F.max(axis=0), s1, "Goldhofer speed (km/h)", "max over Scania speed"),
              (F[i0], s1, "Goldhofer speed (km/h)", f"Scania at {s0[i0]:.1f} km/h"),
              (F.max(axis=1), s0, "Scania speed (km/h)", "max over Goldhofer speed"),
              (F[:, i1], s0, "Scania speed (km/h)", f"Goldhofer at {s1[i1]:.1f} km/h")]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    vmax = np.nanmax(F)
    for ax, (Z, s, ylabel, title) in zip(axes.flat, panels):
        im = ax.pcolormesh(off, s, Z, shading="nearest", vmin=np.nanpercentile(F, 5), vmax=vmax, cmap="viridis")
        ax.plot(x_opt[2], x_opt[1] if "Goldhofer" in ylabel else x_opt[0], "r*", ms=12, label="certified optimum")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        fig.colorbar(im, ax=ax)
    for ax in axes[1]:
        ax.set_xlabel("Goldhofer entry offset (s)")
    axes[0, 0].legend(loc="lower left", fontsize=8)
    fig.suptitle(f"screened {objective} landscape ({np.prod(g.shape):,} combinations); "
                 f"coupled optimum {optimum['optimum']:.4f}")
    save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="asvej_beam_scania_goldhofer")
    p.add_argument("--seed", type=int, default=0, help="jitters the screening grid (0: bounds-aligned grid)")
    p.add_argument("--levels", type=int, nargs=2, default=(100, 60), help="speed levels of the two vehicles")
    p.add_argument("--offsets", type=int, default=201)
    p.add_argument("--candidates", type=int, default=50)
    p.add_argument("--refine", type=int, default=3, help="coupled candidates refined")
    p.add_argument("--max-evals", type=int, default=120, help="coupled runs per refinement")
    p.add_argument("--out", default="logs/certify")
    p.add_argument("--backend", choices=("cpu", "cuda"), default="cpu",
                   help="where the single-vehicle runs and the coupled candidates integrate")
    p.add_argument("--docs", default=str(FIGURES), help="folder of the figures and of the summary JSON")
    p.add_argument("--figure-prefix", default="landscape_",
                   help="figures are <docs>/<prefix><objective>.png (e.g. landscape_plate_ for the plate)")
    a = p.parse_args(argv)
    out = pathlib.Path(a.out) / f"seed{a.seed}"
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    logf = open(out / "log.txt", "w")

    def log(msg):
        line = f"[{time.perf_counter() - start:7.1f} s] {msg}"
        print(line, flush=True)
        logf.write(line + "\n")
        logf.flush()

    base = prepare_base(a.scenario)
    space = SearchSpace.from_scenario(base)
    jitter = float(np.random.default_rng(a.seed).random()) if a.seed else 0.0
    grid = screen_grid(base, space, a.levels, a.offsets, jitter)
    singles, results = single_histories(base, grid, backend=a.backend)
    log(f"{len(results)} single-vehicle runs (lift-off in {sum(r.lift_off for r in results)})")
    screened = screen_all(base, space, grid, singles, objectives=OBJECTIVES)
    log(f"screened {np.prod(grid.shape):,} combinations in {screened.wall_s:.1f} s")
    np.savez_compressed(out / "screened.npz", speeds0=grid.speeds_kmh[0], speeds1=grid.speeds_kmh[1],
                        offsets=grid.entries_s[1], **screened.objectives)
    summary = {"scenario": a.scenario, "seed": a.seed, "grid_shape": list(grid.shape),
               "combinations": int(np.prod(grid.shape)), "single_runs": len(results),
               "screen_wall_s": screened.wall_s, "results": {}}
    for obj in OBJECTIVES:
        res, cands, refs = certify_objective(base, space, screened, obj, a.candidates, a.refine, a.max_evals, log,
                                             a.backend)
        summary["results"][obj] = res
        (out / f"candidates_{obj}.json").write_text(json.dumps(cands, indent=1))
        (out / f"refinement_{obj}.json").write_text(json.dumps(refs, indent=1))
        plot_landscape(screened, obj, res, pathlib.Path(a.docs) / f"{a.figure_prefix}{obj}.png")
        log(f"{obj}: optimum {res['optimum']:.5f} at {res['params']} (last rounds changed it by "
            f"{100 * res['change_last_rounds']:.3f} %, certified {res['certified']})")
    summary["wall_s"] = time.perf_counter() - start
    summary["coupled_crossings"] = len(results) + sum(r["coupled_crossings"] for r in summary["results"].values())
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    save_results(summary, pathlib.Path(a.docs) / f"{a.figure_prefix}certify.json")
    log(f"done: {summary['coupled_crossings']} crossings, {summary['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
