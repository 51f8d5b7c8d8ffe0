"""The ``vbi`` command line.

Each sub-command lives in its own module with ``add_parser(subparsers)``; the
parser's ``func(args)`` returns the ``--json`` object (a dict) and may print
human-readable text to stderr.  A :class:`~vbi_env.errors.ScenarioError`
becomes exit status 2 and one line on stderr, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import warnings

from ..errors import ScenarioError

COMMANDS = ("run", "vehicle", "validate", "modes", "sweep", "search", "compare", "bench", "stats")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vbi", description="Vehicle-bridge interaction simulator")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"{__name__}.{name}_cmd")
        except ModuleNotFoundError as exc:      # a command whose module is not there yet
            if exc.name and exc.name.endswith(f"{name}_cmd"):
                continue
            raise
        module.add_parser(sub)
    return parser


def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and obj != obj:
        return None
    return obj


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.simplefilter("default")
    try:
        out = args.func(args)
    except ScenarioError as exc:
        print(f"vbi {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vbi {args.command}: interrupted", file=sys.stderr)
        return 130
    if getattr(args, "json", False):
        print(json.dumps(_jsonable(out)))
    code = out.get("_exit", 0) if isinstance(out, dict) else 0
    return int(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
