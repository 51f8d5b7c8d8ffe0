"""The ``vbi`` command line.

Each sub-command lives in its own module with ``add_parser(subparsers)``; the
parser's ``func(args)`` returns the ``--json`` object (a dict) and may print
human-readable text to stderr.

Error contract: bad input (a :class:`~vbi_env.errors.ScenarioError`, a bad
argument, an unusable file or folder) is exit status 2 and one line on stderr,
never a traceback.  Any other exception is an internal error: exit status 1
and a short line pointing to ``--debug``, which re-raises it with its traceback.
Warnings are one line each (``vbi run: warning: ...``).
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import pathlib
import sys
import warnings

from ..errors import ScenarioError
from ..io import strict_json
from ..validation import Where, integer, number

COMMANDS = ("run", "vehicle", "validate", "modes", "sweep", "search", "compare", "bench", "stats", "scenarios")
EXIT_INTERNAL, EXIT_USAGE = 1, 2
SCENARIO_HELP = "a scenario TOML file, or the name of a packaged scenario (see vbi scenarios)"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``vbi sweep: error: ...``, exit 2), no usage dump."""

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def count(minimum: int = 1):
    """argparse ``type=`` of an integer option >= ``minimum`` (``--budget``, ``--chunk``, ``--seed`` ...)."""
    def parse(text: str) -> int:
        try:
            return integer(Where("value"), int(text), ge=minimum)
        except ValueError:          # not an integer, or out of range (ScenarioError is a ValueError)
            raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= {minimum}") from None
    parse.__name__ = "integer"
    return parse


def positive(text: str) -> float:
    """argparse ``type=`` of a finite number > 0 (``--rtol``)."""
    try:
        return number(Where("value"), float(text), gt=0.0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number > 0") from None


def output_file(option: str, path) -> pathlib.Path | None:
    """An output file path: not an existing folder, its folder not a file.  None passes."""
    if path is None:
        return None
    path = pathlib.Path(path)
    if path.is_dir():
        raise ScenarioError(f"{option} {path}: is a folder, expected a file name")
    parent = next((p for p in path.parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise ScenarioError(f"{option} {path}: {parent} is a file, not a folder")
    return path


def output_dir(option: str, path) -> pathlib.Path | None:
    """An output folder: absent (it is created) or a folder, never a file.  None passes."""
    if path is None:
        return None
    path = pathlib.Path(path)
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"{option} {path}: is a file, expected a folder")
    return path


def build_parser(commands=COMMANDS) -> argparse.ArgumentParser:
    """The ``vbi`` parser with the sub-commands ``commands`` (default: all)."""
    parser = _Parser(prog="vbi", description="Vehicle-bridge interaction simulator")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error (or any error), show the Python traceback")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in commands:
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
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the Python traceback of an error (as vbi --debug)")


def add_backend(p: argparse.ArgumentParser, default_chunk: int) -> None:
    """``--backend cpu|cuda``: where the batched crossings integrate."""
    p.add_argument("--backend", choices=("cpu", "cuda"), default="cpu",
                   help="cuda: integrate each batch on the GPU, one thread per crossing (extra [cuda]); it pays "
                        f"from thousands of crossings per batch, so raise --chunk from {default_chunk} to e.g. 4096")


def add_allow_scripts(p: argparse.ArgumentParser) -> None:
    """``--allow-scripts``: accept a scenario whose bridge runs a Python script it names."""
    p.add_argument("--allow-scripts", action="store_true",
                   help="run the Python script a bridge names (model = 'opensees'); only for files you trust")


def _one_line(text) -> str:
    return " ".join(str(text).split()) or "(no message)"


def _show_warning(command: str):
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"vbi {command}: warning: {_one_line(message)}", file=sys.stderr)
    return show


def _run(args):
    """``args.func(args)`` with the error contract; returns ``(out, exit status or None)``."""
    name = f"vbi {args.command}"
    try:
        return args.func(args), None
    except ScenarioError as exc:
        if args.debug:
            raise
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
    except OSError as exc:           # an unusable file or folder
        if args.debug:
            raise
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{name}: error: {_one_line(exc.strerror or exc)}{where}", file=sys.stderr)
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return None, 130
    except Exception as exc:        # noqa: BLE001 - the internal-error line, traceback with --debug
        if args.debug:
            raise
        print(f"{name}: internal error: {type(exc).__name__}: {_one_line(exc)} "
              f"(run 'vbi --debug {args.command} ...' for the traceback)", file=sys.stderr)
        return None, EXIT_INTERNAL
    return None, EXIT_USAGE


def _requested(argv) -> tuple:
    """The sub-command named on the command line, alone: building the
    parsers of the others costs a process about 10 ms.  All of them when
    none (or an unknown one) is named, so usage, ``--help`` and the error
    message list every command."""
    for arg in argv:
        if not arg.startswith("-"):
            return (arg,) if arg in COMMANDS else COMMANDS
        if arg not in ("--debug",):         # -h / --help, or an unknown option: the whole parser
            return COMMANDS
    return COMMANDS


def defer_numpy_f2py() -> None:
    """Load ``numpy.f2py`` only if something uses it.

    numba's CPU target imports scipy.linalg, whose array-API layer star-imports
    numpy, and numpy then loads the submodules it names, ``numpy.f2py`` (the
    Fortran wrapper generator) among them: 0.1-0.2 s of a short ``vbi run``
    process, for a module nothing in it uses.  A lazy module
    (:class:`importlib.util.LazyLoader`) stands in for it and runs the real
    one on its first attribute access, so ``numpy.f2py`` still works.
    """
    if "numpy.f2py" in sys.modules:
        return
    spec = importlib.util.find_spec("numpy.f2py")
    if spec is None or spec.loader is None:
        return
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules["numpy.f2py"] = module
    spec.loader.exec_module(module)
    sys.modules["numpy"].f2py = module          # as the import system binds a loaded submodule


def main(argv=None) -> int:
    defer_numpy_f2py()
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_requested(argv))
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = _show_warning(args.command)
        out, status = _run(args)
    if status is not None:
        return status
    if getattr(args, "json", False):
        try:
            print(strict_json(out), flush=True)
        except BrokenPipeError:         # the reader went away (``vbi run ... --json | head``): no traceback
            import os

            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    code = out.get("_exit", 0) if isinstance(out, dict) else 0
    return int(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
