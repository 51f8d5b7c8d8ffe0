"""``vbi compare DIR... [--plot F.png]``: best-found objective vs budget across
search runs (each DIR is a ``vbi search --out`` folder, or a folder holding
several of them).  The logic is :mod:`vbi_env.search.compare`."""
from __future__ import annotations

import sys

from ..search.compare import find_runs, plot, run_rows, summarize
from . import add_common, output_file


def add_parser(sub):
    p = sub.add_parser("compare", help="compare search runs (best found vs crossings)")
    p.add_argument("dirs", nargs="+", metavar="DIR")
    p.add_argument("--plot", metavar="F.png", help="write the best-found-vs-budget plot")
    add_common(p)
    p.set_defaults(func=run)


def _fmt(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or ``-`` right-aligned for None (a run without rows)."""
    return format(value, spec) if value is not None else "-".rjust(int(spec.split(".")[0]))


def run(args) -> dict:
    output_file("--plot", args.plot)
    runs = find_runs(args.dirs)
    out = {"methods": summarize(runs), "runs": run_rows(runs)}
    if args.plot:
        out["plot"] = plot(runs, args.plot)
    if not args.json:
        print(f"{'method':8s} {'runs':>4s} {'best mean':>10s} {'std':>8s} {'max':>8s} {'wall s':>8s}", file=sys.stdout)
        for m, s in out["methods"].items():
            print(f"{m:8s} {s['runs']:4d} {_fmt(s['best_mean'], '10.4f')} {_fmt(s['best_std'], '8.4f')} "
                  f"{_fmt(s['best_max'], '8.4f')} {_fmt(s['wall_s_mean'], '8.1f')}", file=sys.stdout)
        if args.plot:
            print(f"plot: {out['plot']}", file=sys.stdout)
    return out
