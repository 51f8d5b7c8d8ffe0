"""What the suspension friction law does to the published results (the friction-law study).

The study pages ran with the regularised law (``solver.friction = "smooth"``,
``dt = 1`` ms); the default is the unregularised Coulomb law with the
accuracy-chosen step (``friction = "coulomb"``, ``dt = "auto"``). This script
reruns, side by side with both settings:

* the four certified optima (``docs/figures/certified_optimum.csv``) at their
  certified speeds and timing, and a local compass search from there with
  the default (``--refine-evals`` coupled runs each: where the optimum moves
  nearby; not a new certificate, which screens the whole box);
* the closed-loop answer (the packaged ``asvej_beam_closed_loop_worst``);
* the Monte Carlo grid (both vehicles, classes A-C, three speeds) with
  ``--runs`` runs per cell on the same roads for both laws (paired).

It writes ``docs/figures/friction_law_points.csv`` and
``docs/figures/friction_law_mc.csv``.

    python studies/friction_law_effect.py --runs 32 --seed 1
"""
from __future__ import annotations

import argparse
import csv
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))

from _figures import FIGURES  # noqa: E402

import vbi_env  # noqa: E402
from vbi_env.search.screen import pattern_refine  # noqa: E402
from vbi_env.search.space import SearchSpace, evaluate_params  # noqa: E402
from vbi_env.scenario import get_key  # noqa: E402
from vbi_env.stats import monte_carlo  # noqa: E402

#: The settings compared: what the study pages ran with, and the default.
PUBLISHED = {"solver.friction": "smooth", "solver.dt": 0.001}
DEFAULT = {"solver.friction": "coulomb", "solver.dt": "auto"}
CERTIFIED = {"beam": "asvej_beam_scania_goldhofer", "plate": "asvej_scania_goldhofer"}
MC_CELLS = {"scania": ("asvej_scania", (30.0, 60.0, 80.0)), "goldhofer": ("asvej_goldhofer", (30.0, 45.0, 60.0))}


def _number(text: str) -> float:
    return float(text.split()[0])


def certified_points() -> list[tuple[str, vbi_env.Scenario, float]]:
    """(label, scenario at the certified optimum, certified objective) per row of the certificate."""
    out = []
    with open(FIGURES / "certified_optimum.csv") as f:
        for row in csv.DictReader(f):
            sc = vbi_env.load_scenario(CERTIFIED[row["model"]], {
                "search.objective": row["objective"], "vehicles.0.speed_kmh": _number(row["scania_kmh"]),
                "vehicles.1.speed_kmh": _number(row["goldhofer_kmh"]),
                "vehicles.1.entry_time": _number(row["offset_s"])})
            out.append((f"certified {row['model']} {row['objective']} optimum", sc, float(row["optimum"])))
    return out


def local_refine(sc, f0: float, max_evals: int) -> tuple[np.ndarray, float]:
    """Compass search (maximisation) from the scenario's own parameters, steps
    from 1/40 to 1/640 of each parameter's range."""
    space = SearchSpace.from_scenario(sc)
    x0 = np.array([float(get_key(sc.raw, k)) for k in space.keys], float)
    step = (space.high - space.low) / 40.0

    def objectives(X):
        return [i["objective"] for i in evaluate_params(sc, space, X)[0]]

    x, f, _ = pattern_refine(objectives, x0, f0, space.low, space.high, step, step / 16.0, max_evals)
    return x, f


def point_rows(refine_evals: int) -> list[dict]:
    points = certified_points()
    points.append(("closed-loop worst (PPO)", vbi_env.load_scenario("asvej_beam_closed_loop_worst"), None))
    rows = []
    for label, sc, published in points:
        old, new = (vbi_env.simulate(vbi_env.with_overrides(sc, s), record_history=False) for s in (PUBLISHED, DEFAULT))
        row = {"crossing": label, "objective": sc.search.objective,
               "published_value": "" if published is None else f"{published:.5f}",
               "smooth_1ms": f"{old.objective:.5f}", "coulomb_auto": f"{new.objective:.5f}",
               "change_pct": f"{(new.objective / old.objective - 1) * 100:+.2f}",
               "coulomb_dt_ms": f"{new.scenario.dt_s * 1e3:.3g}", "coulomb_local_optimum": "", "at": ""}
        if published is not None and refine_evals > 0:
            x, f = local_refine(vbi_env.with_overrides(sc, DEFAULT), new.objective, refine_evals)
            row["coulomb_local_optimum"] = f"{f:.5f}"
            row["at"] = " / ".join(f"{v:.4g}" for v in x)
        rows.append(row)
        print(row, flush=True)
    return rows


def mc_rows(runs: int, seed: int) -> list[dict]:
    rows = []
    for vehicle, (name, speeds) in MC_CELLS.items():
        for road_class in "ABC":
            for speed in speeds:
                base = {"road.profile": "iso8608", "road.class": road_class, "vehicles.0.speed_kmh": speed}
                res = [monte_carlo(name, runs, seed=seed, progress=False, overrides={**base, **s}, chunk=32)
                       for s in (PUBLISHED, DEFAULT)]
                a, b = (np.array([r["daf_max"] for r in x.rows], float) for x in res)
                d = b - a
                rows.append({"vehicle": vehicle, "speed_kmh": f"{speed:g}", "road_class": road_class, "runs": runs,
                             "smooth_mean": f"{a.mean():.4f}", "coulomb_mean": f"{b.mean():.4f}",
                             "smooth_p95": f"{np.quantile(a, 0.95):.4f}", "coulomb_p95": f"{np.quantile(b, 0.95):.4f}",
                             "paired_mean_diff": f"{d.mean():+.4f}",
                             "paired_diff_95ci": f"{1.96 * d.std(ddof=1) / np.sqrt(runs):.4f}"})
                print(rows[-1], flush=True)
    return rows


def write_csv(rows: list[dict], path: pathlib.Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=32, help="Monte Carlo runs per cell and law")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--refine-evals", type=int, default=60, help="coupled runs of each local search (0: none)")
    p.add_argument("--skip-mc", action="store_true")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    write_csv(point_rows(a.refine_evals), FIGURES / "friction_law_points.csv")
    if not a.skip_mc:
        write_csv(mc_rows(a.runs, a.seed), FIGURES / "friction_law_mc.csv")
    print(f"done in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
