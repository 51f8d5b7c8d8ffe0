"""``vbi search SCENARIO --method M --budget N [--seed S] [--out DIR]``: worst-case search."""
from __future__ import annotations

import sys

from ..scenario import parse_sets
from . import SCENARIO_HELP, add_allow_scripts, add_common, count, output_dir


def add_parser(sub):
    from ..search import METHODS

    p = sub.add_parser("search", help="worst-case scenario search over the scenario's [search] space")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--method", default="random", choices=METHODS)
    p.add_argument("--budget", type=count(1), default=32, help="crossings to simulate (default 32)")
    p.add_argument("--seed", type=count(0), default=0)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (history.csv/json, best.toml); re-running on it resumes")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--workers", type=count(1), default=None, help="run the crossings in N local processes")
    p.add_argument("--executor", choices=("inprocess", "process", "ray"), default=None,
                   help="where crossings run (default: in-process batches; --workers N: processes)")
    p.add_argument("--no-record", action="store_true",
                   help="do not write the rerun recording of the worst crossing (DIR/best.rrd)")
    p.add_argument("--backend", choices=("cpu", "cuda"), default="cpu",
                   help="cuda: integrate the candidates' batches on the GPU, one thread per crossing (extra "
                        "[cuda]); it pays for --method screen, whose batches hold thousands of crossings")
    add_common(p)
    add_allow_scripts(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    from ..scenario import load_scenario
    from ..search import run_search

    from ..executors import make_executor

    output_dir("--out", args.out)
    sc = load_scenario(args.scenario, parse_sets(args.set), allow_scripts=args.allow_scripts)
    executor = (make_executor(args.executor, args.workers, backend=args.backend)
                if (args.executor or args.workers or args.backend != "cpu") else None)
    try:
        out = run_search(sc, method=args.method, budget=args.budget, seed=args.seed,
                         out_dir=args.out, progress=not args.no_progress, executor=executor)
    finally:
        if executor is not None:
            executor.close()
    if not args.no_record and out.get("best_scenario"):
        import pathlib

        from ..recording import record
        from ..simulation import simulate

        best = simulate(load_scenario(out["best_scenario"], allow_scripts=args.allow_scripts))
        out["best_recording"] = str(record(best, pathlib.Path(out["out_dir"]) / "best.rrd"))
        out["best_daf"] = best.daf_max
        out["best_peak"] = best.peak
    if not args.json:
        print(f"search {out['method']} (seed {out['seed']}): {out['crossings']} crossings in {out['wall_s']:.1f} s, "
              f"best {out['objective']} = {out['best_objective']:.4f}", file=sys.stdout)
        for k, v in (out["best_info"] or {}).get("params", {}).items():
            print(f"  {k} = {v:.4f}", file=sys.stdout)
        if "best_recording" in out:
            print(f"  worst crossing: DAF {out['best_daf']:.4f}, peak {out['best_peak']:.4f}; "
                  f"recording {out['best_recording']} (open with: rerun {out['best_recording']})", file=sys.stdout)
        print(f"best scenario: {out['best_scenario']}   history: {out['out_dir']}/history.csv", file=sys.stdout)
    return out
