"""``vbi bench``: the performance benchmark (see :mod:`vbi_env.bench`)."""
from __future__ import annotations

import sys

from . import add_common, count, positive


def add_parser(sub):
    p = sub.add_parser("bench", help="performance benchmark: single crossing, batched throughput, "
                                     "speed-up and DAF agreement vs the solve_ivp reference")
    p.add_argument("--scenario", default=None,
                   help="benchmark scenario, a file or a packaged name (default asvej_bench, the plate Åsvej model; "
                        "asvej_beam_rough is the beam stand-in)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: batch sizes 1 and 4, one repeat, reference at rtol 1e-6")
    p.add_argument("--batch-sizes", default=None, metavar="N,N,...",
                   help="batch sizes of the throughput test (default 1,16,64,256)")
    p.add_argument("--repeats", type=count(1), default=None, help="repeats of the single-crossing timing (best is kept)")
    p.add_argument("--no-reference", action="store_true", help="skip the solve_ivp reference")
    p.add_argument("--rtol", type=positive, default=None, help="reference tolerance (default 1e-9)")
    p.add_argument("--workers", type=count(1), default=None,
                   help="also measure N local worker processes on the largest batch")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--work-precision", action="store_true",
                   help="work-precision diagram instead: error against CPU cost, vbi_env at several steps and "
                        "solve_ivp at rtol 1e-3 .. 1e-9 (--quick: three steps, two tolerances, a short crossing)")
    p.add_argument("--plot", metavar="F.png", default=None, help="with --work-precision: write the log-log figure")
    p.add_argument("--friction", choices=("smooth", "none"), default=None,
                   help="with --work-precision: the friction law both solvers run (default: the scenario's if "
                        "solve_ivp can integrate it, else smooth)")
    p.add_argument("--backend", choices=("cpu", "cuda"), default="cpu",
                   help="cuda: batched throughput on the GPU (one thread per crossing, extra [cuda]) at batch "
                        "sizes 1024 .. 65536 (or --batch-sizes) beside the CPU at batch 256 in the same run, and "
                        "the largest relative difference of their results")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    from ..bench import print_bench, run_bench
    from ..errors import ScenarioError
    from ..packaged import scenario_path
    from ..scenario import parse_sets

    sizes = None
    if args.batch_sizes:
        try:
            sizes = tuple(int(x) for x in args.batch_sizes.split(",") if x.strip())
        except ValueError:
            raise ScenarioError(f"--batch-sizes {args.batch_sizes!r} must be integers separated by commas") from None
        if not sizes or min(sizes) < 1:
            raise ScenarioError(f"--batch-sizes {args.batch_sizes!r} must be positive integers")
    scenario = None if args.scenario is None else scenario_path(args.scenario, "--scenario file")
    if (args.plot or args.friction) and not args.work_precision:
        raise ScenarioError("--plot and --friction need --work-precision")
    if args.work_precision:
        if args.backend != "cpu":
            raise ScenarioError("--work-precision measures the CPU kernels: leave out --backend")
        return _work_precision(args, scenario)
    if args.backend != "cpu":
        return _backend(args, scenario, sizes)
    out = run_bench(scenario, quick=args.quick, batch_sizes=sizes, repeats=args.repeats,
                    reference=not args.no_reference, rtol=args.rtol, workers=args.workers,
                    overrides=parse_sets(args.set))
    if not args.json:
        print_bench(out, file=sys.stdout)
    return out


def _work_precision(args, scenario) -> dict:
    from ..bench import print_work_precision, run_work_precision
    from ..scenario import parse_sets
    from . import output_file

    output_file("--plot", args.plot)
    out = run_work_precision(scenario, quick=args.quick, friction=args.friction, overrides=parse_sets(args.set),
                             plot=args.plot)
    if not args.json:
        print_work_precision(out, file=sys.stdout)
    return out


def _backend(args, scenario, sizes) -> dict:
    from ..bench import print_backend_bench, run_backend_bench
    from ..errors import ScenarioError
    from ..scenario import parse_sets

    if args.workers or args.no_reference or args.rtol or args.repeats:
        raise ScenarioError("--backend cuda measures batched throughput only: leave out --workers, --no-reference, "
                            "--rtol and --repeats")
    out = run_backend_bench(scenario, backend=args.backend, quick=args.quick, batch_sizes=sizes,
                            overrides=parse_sets(args.set))
    if not args.json:
        print_backend_bench(out, file=sys.stdout)
    return out
