"""``vbi stats SCENARIO --runs N``: Monte Carlo statistics (:mod:`vbi_env.stats`)."""
from __future__ import annotations

import sys

from ..scenario import parse_sets
from . import SCENARIO_HELP, add_backend, add_common, count, output_dir, output_file, positive


def add_parser(sub):
    p = sub.add_parser("stats", help="Monte Carlo statistics over road draws and parameter distributions")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--runs", type=count(1), required=True, help="number of runs N")
    p.add_argument("--seed", type=count(0), default=0, help="root of the seed tree (default 0)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                   help="uniform(a,b), normal(m,s), truncnormal(m,s,a,b), lognormal(m,s) (of the underlying "
                        "normal) or choice(a,b,...); repeat for several keys")
    p.add_argument("--fixed-road", action="store_true",
                   help="keep the scenario's road.seed for every run (default: each run draws its own ISO road)")
    p.add_argument("--budget-s", type=positive, default=None, help="stop after about this wall time (s)")
    p.add_argument("--out", metavar="DIR", help="write runs.csv there after each chunk; resume a study found there")
    p.add_argument("--plot", metavar="F.png", help="DAF histogram with code allowances, and convergence")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--chunk", type=count(1), default=16, help="runs per batched integration (default 16)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend(p, 16)
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    from ..stats import monte_carlo, parse_vary, plot_stats

    output_dir("--out", args.out)
    output_file("--plot", args.plot)
    varies = [parse_vary(t) for t in args.vary]
    result = monte_carlo(args.scenario, args.runs, seed=args.seed, vary=varies, budget_s=args.budget_s,
                         out_dir=args.out, fixed_road=args.fixed_road, chunk=args.chunk,
                         progress=not args.no_progress, overrides=parse_sets(args.set), backend=args.backend)
    out = result.to_dict()
    if args.plot:
        out["plot"] = str(plot_stats(result, args.plot))
    if not args.json:
        print_summary(out, file=sys.stdout)
    return out


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def print_summary(out: dict, file=sys.stdout) -> None:
    print(f"{out['scenario']}: {out['runs']} runs, seed {out['seed']} (stopped by {out['stopped_by']}, "
          f"{out['wall_time_s']:.1f} s)", file=file)
    cols = ("mean", "std", "p05", "p50", "p95", "p99")
    print(f"{'quantity':36s} " + " ".join(f"{c:>8s}" for c in cols) + f" {'p95 95% CI':>19s} {'Gumbel 5%':>9s}",
          file=file)
    lines = [("daf_max", out["daf_max"])]
    lines += [(f"{e['name']}.{q}", e[q]) for e in out["effects"] for q in ("daf", "dynamic_extreme")]
    for name, s in lines:
        ci = "-" if s["p95_ci"] is None else f"[{s['p95_ci'][0]:.4g}, {s['p95_ci'][1]:.4g}]"
        print(f"{name[:36]:36s} " + " ".join(f"{_fmt(s[c]):>8s}" for c in cols)
              + f" {ci:>19s} {_fmt(s['characteristic']['value']):>9s}", file=file)
    print("code allowances: " + "; ".join(f"{a['value']:.2f} {a['label']}" for a in out["code_allowances"]),
          file=file)
    print(out["note"], file=file)
