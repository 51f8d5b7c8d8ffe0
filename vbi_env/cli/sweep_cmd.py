"""``vbi sweep SCENARIO --param KEY=START:STOP:N ...``: parameter sweeps."""
from __future__ import annotations

import sys

from ..scenario import load_scenario, parse_sets
from . import SCENARIO_HELP, add_allow_scripts, add_backend, add_common, count, output_file


def add_parser(sub):
    p = sub.add_parser("sweep", help="parameter sweep (e.g. DAF vs speed)")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--param", action="append", default=[], metavar="KEY=START:STOP:N",
                   help="swept key and its grid (repeat for a 2-D grid)")
    p.add_argument("--plot", metavar="F.png", help="plot DAF / peak vs the parameter (2-D: heat map)")
    p.add_argument("--csv", metavar="F.csv", help="write the rows as CSV")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--chunk", type=count(1), default=64, help="crossings per batched integration (default 64)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--workers", type=count(1), default=None, help="run the crossings in N local processes")
    p.add_argument("--executor", choices=("inprocess", "process", "ray"), default=None,
                   help="where crossings run (default: in-process batches; --workers N: processes)")
    add_backend(p, 64)
    add_common(p)
    add_allow_scripts(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    from ..errors import ScenarioError
    from ..sweep import parse_param, plot_sweep, run_sweep

    params = [parse_param(t) for t in args.param]
    if not params:
        raise ScenarioError("give at least one --param KEY=START:STOP:N")
    output_file("--csv", args.csv)
    output_file("--plot", args.plot)
    sc = load_scenario(args.scenario, parse_sets(args.set), allow_scripts=args.allow_scripts)
    from ..executors import make_executor

    with make_executor(args.executor, args.workers, batch_size=args.chunk, backend=args.backend) as executor:
        out = run_sweep(sc, params, progress=not args.no_progress, chunk=args.chunk, csv_path=args.csv,
                        executor=executor)
    if args.plot:
        out["plot"] = str(plot_sweep(out["rows"], params, args.plot, resonance=out["resonance"],
                                     title=f"{sc.name}: DAF sweep"))
    if not args.json:
        print_rows(out, params, file=sys.stdout)
    return out


def print_rows(out: dict, params, file=sys.stdout) -> None:
    keys = [p[0] for p in params]
    rows = out["rows"]
    effects = [k[:-4] for k in rows[0] if k.endswith(".daf")] if rows else []
    print(" ".join(f"{k.rsplit('.', 1)[-1]:>12s}" for k in keys) + " "
          + " ".join(f"{e[:18]:>18s}" for e in effects) + f" {'daf_max':>8s}", file=file)
    for r in rows:
        cells = [f"{r[k]:12.4g}" for k in keys]
        cells += ["%18s" % ("-" if r[f"{e}.daf"] is None else f"{r[f'{e}.daf']:.4f}") for e in effects]
        cells.append("%8s" % ("-" if r["daf_max"] is None else f"{r['daf_max']:.4f}"))
        print(" ".join(cells), file=file)
    for res in out.get("resonance", []):
        print(f"resonance v = f1 d: d = {res['spacing_m']:g} m, f1 = {res['f1_hz']:.3f} Hz -> "
              f"{res['speed']:.1f} {res['unit']}", file=file)
