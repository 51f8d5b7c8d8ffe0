"""The one input-checking layer: every reader of user input calls these checkers.

Scenario files, ``--set`` values, road, vehicle, bridge and modal data, search
and sweep parameters, CLI numbers and env arguments are turned into checked
Python values here, or into one :class:`~vbi_env.errors.ScenarioError` with one
message format::

    case.toml:7: bridge.EI = 'stiff': expected a number > 0
    case.toml:3: bridge.spans is missing: expected a list of numbers > 0
    case.toml:12: solver.foo: unknown key (allowed: contact, dt, friction, ...)

(file and line when known, the dotted key, the repr of the value, what was
expected).  Rules shared by every reader:

* a bool is not a number and a float is not an integer (``n_modes = 2.5`` and
  ``n_modes = true`` are errors); numbers must be finite;
* choices are exact (``quasi_static_correction = "false"`` is not a bool);
* unknown keys are errors naming the key and its line.

:class:`Where` says where a value comes from (dotted key + :class:`Origins`, the
file/line of every key); :class:`Table` reads a checked value per key.
"""
from __future__ import annotations

import contextlib
import math
import os
import pathlib
import re
import warnings
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np

from .errors import ScenarioError

REQUIRED = object()       # default of a key that must be given
REPR_MAX_CHARS = 60       # longer value reprs are shortened so a message stays one line


# ====================================================================== where
_HEADER_RE = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY_RE = re.compile(r"""^\s*((?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*'))*)\s*=""")


def _split_key(text: str) -> list[str]:
    parts = re.findall(r"""[A-Za-z0-9_-]+|"[^"]*"|'[^']*'""", text)
    return [p[1:-1] if p[:1] in "\"'" else p for p in parts]


def toml_key_lines(text: str, prefix: str = "") -> dict[str, int]:
    """Line number (1-based) of every table header and key of a TOML text.

    Keys are dotted as ``--set`` spells them, arrays of tables numbered from
    0: ``vehicles.1.speed_kmh``, ``bridge.columns.0.x``.  Lines inside
    multi-line arrays or strings that look like ``key =`` may be
    attributed to the enclosing table; that only affects the line shown.
    """
    lines: dict[str, int] = {}
    arrays: dict[str, int] = {}
    table = prefix
    for no, line in enumerate(text.splitlines(), start=1):
        head = _HEADER_RE.match(line)
        if head and "=" not in head.group(2):
            parts, cur = _split_key(head.group(2)), prefix
            for i, part in enumerate(parts):
                cur = f"{cur}.{part}" if cur else part
                last = i == len(parts) - 1
                if last and head.group(1) == "[[":
                    arrays[cur] = arrays.get(cur, -1) + 1
                    lines.setdefault(cur, no)
                    cur = f"{cur}.{arrays[cur]}"
                elif cur in arrays:
                    cur = f"{cur}.{arrays[cur]}"
            table = cur
            lines.setdefault(table, no)
            continue
        key = _KEY_RE.match(line)
        if key:
            dotted = ".".join(_split_key(key.group(1)))
            lines.setdefault(f"{table}.{dotted}" if table else dotted, no)
    return lines


@dataclass(frozen=True)
class Origins:
    """Where each dotted key came from: ``"case.toml:7"``, ``"--set"``, ...
    (a plain dict, so a Scenario holding it pickles for worker processes).

    ``locate(key)`` returns the entry of the key or of its nearest ancestor
    (a key missing from a table points at the table), else ``default``.
    """

    default: str = ""
    at: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def from_toml(cls, path, text: str | None, prefix: str = "") -> "Origins":
        lines = toml_key_lines(text, prefix) if text else {}
        return cls(str(path), {k: f"{path}:{n}" for k, n in lines.items()})

    def locate(self, key: str) -> str:
        while key:
            if key in self.at:
                return self.at[key]
            key = key.rpartition(".")[0]
        return self.at.get("", self.default)

    def over(self, other: "Origins") -> "Origins":
        """These origins with ``other``'s entries winning (``other`` is the layer on top)."""
        return Origins(other.default or self.default, {**self.at, **other.at})

    def overridden(self, keys: Iterable[str], label: str = "--set") -> "Origins":
        """Origins after ``--set`` overrides of ``keys``: those keys (and what is below them) point at ``label``."""
        keys = list(keys)
        if not keys:
            return self
        kept = {k: v for k, v in self.at.items() if not any(k == o or k.startswith(o + ".") for o in keys)}
        return Origins(self.default, {**kept, **{k: label for k in keys}})


NO_ORIGINS = Origins()


def _short_repr(value) -> str:
    text = ("true" if value else "false") if isinstance(value, bool) else repr(value)
    text = " ".join(text.split())       # a numpy array's repr spans lines: keep the message on one line
    return text if len(text) <= REPR_MAX_CHARS else text[:REPR_MAX_CHARS - 5] + " ...>"


short_repr = _short_repr       # the repr used in messages (one line, at most REPR_MAX_CHARS)


@dataclass(frozen=True)
class Where:
    """A dotted key and where it came from; builds the one-line messages."""

    key: str = ""
    origins: Origins = NO_ORIGINS

    def at(self, part) -> "Where":
        """The child key ``part`` (a name or a list index)."""
        return Where(f"{self.key}.{part}" if self.key else str(part), self.origins)

    def _prefix(self) -> str:
        loc = self.origins.locate(self.key)
        return f"{loc}: " if loc else ""

    def error(self, value, expected: str) -> ScenarioError:
        """``loc: key = value: expected ...`` (raise it)."""
        return ScenarioError(f"{self._prefix()}{self.key or 'value'} = {_short_repr(value)}: expected {expected}")

    def missing(self, expected: str) -> ScenarioError:
        return ScenarioError(f"{self._prefix()}{self.key} is missing: expected {expected}")

    def unknown(self, allowed: Iterable[str]) -> ScenarioError:
        return ScenarioError(f"{self._prefix()}{self.key}: unknown key (allowed: {', '.join(sorted(allowed))})")

    def problem(self, text: str) -> ScenarioError:
        """Any other message about this key: ``loc: key: text``."""
        return ScenarioError(f"{self._prefix()}{self.key}: {text}")

    def warn(self, text: str) -> None:
        warnings.warn(f"{self._prefix()}{self.key}: {text}", stacklevel=3)


def where(key: str = "", origins: Origins | None = None, label: str | None = None) -> Where:
    """A :class:`Where` for ``key``; ``label`` (e.g. ``"vehicle 'force'"``) names the source when there is no file."""
    if origins is None:
        origins = Origins(label or "")
    return Where(key, origins)


# ============================================================== value checks
@dataclass(frozen=True)
class Bounds:
    """An interval; ``None`` ends are open.  ``gt``/``lt`` exclusive, ``ge``/``le`` inclusive."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def contains(self, v: float) -> bool:
        return ((self.gt is None or v > self.gt) and (self.ge is None or v >= self.ge)
                and (self.lt is None or v < self.lt) and (self.le is None or v <= self.le))

    def describe(self) -> str:
        lo = ("(", self.gt) if self.gt is not None else ("[", self.ge) if self.ge is not None else None
        hi = (")", self.lt) if self.lt is not None else ("]", self.le) if self.le is not None else None
        if lo and hi:
            return f" in {lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
        if lo:
            return f" {'>' if lo[0] == '(' else '>='} {lo[1]:g}"
        if hi:
            return f" {'<' if hi[0] == ')' else '<='} {hi[1]:g}"
        return ""


def is_number(value) -> bool:
    """A real number (int or float, numpy's too; not a bool), possibly non-finite."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def number(w: Where, value, **bounds) -> float:
    """A finite number (not a bool) inside ``Bounds(**bounds)``."""
    b = Bounds(**bounds)
    if not is_number(value) or not math.isfinite(value) or not b.contains(value):
        raise w.error(value, f"a number{b.describe()}")
    return float(value)


def integer(w: Where, value, **bounds) -> int:
    """An int (not a bool, not a float) inside ``Bounds(**bounds)``."""
    b = Bounds(**bounds)
    if not _is_int(value) or not b.contains(value):
        raise w.error(value, f"an integer{b.describe()}")
    return int(value)


def boolean(w: Where, value) -> bool:
    """``true`` or ``false`` (a TOML bool; strings and numbers are errors)."""
    if not isinstance(value, bool):
        raise w.error(value, "true or false")
    return value


def choice(w: Where, value, options) -> Any:
    """One of ``options`` exactly."""
    if isinstance(value, bool) or not any(type(value) is type(o) and value == o for o in options):
        raise w.error(value, "one of " + ", ".join(map(repr, options)))
    return value


def string(w: Where, value, nonempty: bool = True) -> str:
    if not isinstance(value, str) or (nonempty and not value):
        raise w.error(value, "a non-empty string" if nonempty else "a string")
    return value


def numbers(w: Where, value, *, length: int | None = None, min_length: int = 1, scalar_ok: bool = False,
            **bounds) -> tuple:
    """A list of finite numbers within bounds (``scalar_ok``: a bare number is a list of one)."""
    if scalar_ok and is_number(value):
        value = [value]
    b = Bounds(**bounds)
    size = f"{length} numbers" if length is not None else "a list of numbers"
    expected = f"{size}{b.describe()}"
    if not isinstance(value, list) or (length is not None and len(value) != length) or len(value) < min_length:
        raise w.error(value, expected)
    if not all(is_number(v) and math.isfinite(v) and b.contains(v) for v in value):
        raise w.error(value, expected)
    return tuple(float(v) for v in value)


def damping_ratios(w: Where, value, n_modes: int) -> tuple:
    """Modal damping ratios: one number in [0, 1) for every mode, or a list of
    at least ``n_modes`` of them (the first ``n_modes`` are used)."""
    if is_number(value):
        return (number(w, value, ge=0.0, lt=1.0),) * n_modes
    seq = list(value) if isinstance(value, (list, tuple, np.ndarray)) else value
    expected = f"a number in [0, 1) or a list of at least {n_modes} of them (one per mode)"
    if not isinstance(seq, list) or len(seq) < n_modes:
        raise w.error(value, expected)
    if not all(is_number(v) and math.isfinite(v) and 0.0 <= v < 1.0 for v in seq):
        raise w.error(value, expected)
    return tuple(float(v) for v in seq[:n_modes])


def integers(w: Where, value, *, length: int, **bounds) -> tuple:
    """A list of ``length`` ints within bounds."""
    b = Bounds(**bounds)
    if (not isinstance(value, list) or len(value) != length
            or not all(_is_int(v) and b.contains(v) for v in value)):
        raise w.error(value, f"{length} integers{b.describe()}")
    return tuple(int(v) for v in value)


def mapping(w: Where, value) -> dict:
    if not isinstance(value, dict):
        raise w.error(value, "a table")
    return value


def check_keys(w: Where, table: dict, allowed) -> None:
    """Raise on the first key of ``table`` not in ``allowed``, naming it and its line."""
    for key in table:
        if key not in allowed:
            raise w.at(key).unknown(allowed)


def finite_array(w: Where, values, what: str = "finite values"):
    """A float array with no NaN/inf (``w`` names the array, e.g. ``modal data shapes``)."""
    a = np.asarray(values, dtype=float)
    bad = ~np.isfinite(np.atleast_1d(a))
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        at = "" if a.ndim == 0 else f"element {index if len(index) > 1 else index[0]} "
        raise w.problem(f"{at}is {float(np.atleast_1d(a)[bad][0])!r}: expected {what}")
    return a


def speed_profile(w: Where, value, *, min_speed_kmh: float, max_abs_x_m: float,
                  max_speed_kmh: float = math.inf) -> tuple:
    """``[[x_m, speed_kmh], ...]``: at least two points, ``x`` strictly increasing
    within ``+-max_abs_x_m``, speeds in ``[min_speed_kmh, max_speed_kmh]``; returns the pairs as floats."""
    speeds = (f"speeds >= {min_speed_kmh:g} km/h" if math.isinf(max_speed_kmh)
              else f"speeds >= {min_speed_kmh:g} and <= {max_speed_kmh:g} km/h")
    expected = (f"a list of at least two [x_m, speed_kmh] pairs, x strictly increasing in "
                f"[-{max_abs_x_m:g}, {max_abs_x_m:g}] m, {speeds}")
    if not isinstance(value, list) or len(value) < 2:
        raise w.error(value, expected)
    points = []
    for i, pair in enumerate(value):
        x, v = numbers(w.at(i), pair, length=2)
        if abs(x) > max_abs_x_m or not min_speed_kmh <= v <= max_speed_kmh or (points and x <= points[-1][0]):
            raise w.at(i).error(pair, expected)
        points.append((x, v))
    return tuple(points)


_KEY_PART_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*|[0-9]+")
DOTTED_KEY_EXPECTED = "a dotted scenario key (key names and list indices >= 0, e.g. vehicles.0.speed_kmh)"


def _bad_key_part(key: str) -> str | None:
    """The first part of a dotted key that is no key name or list index (None if all are).
    After ``vehicles.N.params.`` the rest is a path into the vehicle data: only non-empty parts."""
    parts = key.split(".")
    fixed = 3 if len(parts) > 3 and parts[0] == "vehicles" and parts[2] == "params" else len(parts)
    for i, part in enumerate(parts):
        if not (_KEY_PART_RE.fullmatch(part) if i < fixed else part.strip()):
            return part
    return None


def dotted_key(w: Where, value) -> str:
    """A dotted scenario key as ``--set``, ``--param``, ``--vary`` and ``[search.params]``
    name it (``vehicles.0.speed_kmh``): non-empty parts, list indices >= 0
    (``vehicles.-1`` is not a key); surrounding blanks are dropped."""
    key = value.strip() if isinstance(value, str) else value
    if not isinstance(key, str) or not key:
        raise w.error(value, DOTTED_KEY_EXPECTED)
    bad = _bad_key_part(key)
    if bad is not None:
        raise w.error(value, f"{DOTTED_KEY_EXPECTED}; {'an empty part' if not bad.strip() else repr(bad)} is neither")
    return key


def inside(w: Where, value: float, low: float, high: float, what: str) -> float:
    """A coordinate inside the closed interval ``[low, high]`` (``what`` says which, e.g. ``"on the deck"``)."""
    if not low <= value <= high:
        raise w.error(value, f"a number in [{low:g}, {high:g}] ({what})")
    return value


# ==================================================================== tables
class Table:
    """A checked view of one input table: ``Table(cfg, where("bridge", origins), ALLOWED)``.

    Each reader takes the key, a default (``REQUIRED``: the key must be
    given) and the check's options, and returns the checked value.
    """

    def __init__(self, data, w: Where, allowed=None):
        self.data = mapping(w, data)
        self.where = w
        if allowed is not None:
            check_keys(w, self.data, allowed)

    def __contains__(self, key) -> bool:
        return key in self.data

    def get(self, key, default=None):
        return self.data.get(key, default)

    def _read(self, key, default, expected: str, check, *args, **kw):
        w = self.where.at(key)
        if key not in self.data:
            if default is REQUIRED:
                raise w.missing(expected)
            return default
        return check(w, self.data[key], *args, **kw)

    def number(self, key, default=REQUIRED, **bounds) -> float:
        return self._read(key, default, f"a number{Bounds(**bounds).describe()}", number, **bounds)

    def integer(self, key, default=REQUIRED, **bounds) -> int:
        return self._read(key, default, f"an integer{Bounds(**bounds).describe()}", integer, **bounds)

    def boolean(self, key, default=REQUIRED) -> bool:
        return self._read(key, default, "true or false", boolean)

    def choice(self, key, options, default=REQUIRED):
        return self._read(key, default, "one of " + ", ".join(map(repr, options)), choice, options)

    def string(self, key, default=REQUIRED, nonempty: bool = True) -> str:
        return self._read(key, default, "a string", string, nonempty)

    def numbers(self, key, default=REQUIRED, **kw) -> tuple:
        return self._read(key, default, "a list of numbers", numbers, **kw)

    def integers(self, key, default=REQUIRED, **kw) -> tuple:
        return self._read(key, default, "a list of integers", integers, **kw)

    def table(self, key, allowed=None, default=REQUIRED) -> "Table":
        w = self.where.at(key)
        if key not in self.data:
            if default is REQUIRED:
                raise w.missing("a table")
            return Table(default, w, allowed)
        return Table(self.data[key], w, allowed)

    def tables(self, key, allowed=None) -> list["Table"]:
        """An array of tables (``[[key]]``), possibly empty."""
        w = self.where.at(key)
        value = self.data.get(key, [])
        if not isinstance(value, list):
            raise w.error(value, f"an array of tables [[{w.key}]]")
        return [Table(v, w.at(i), allowed) for i, v in enumerate(value)]


# ============================================================ search history
#: Row values that may be ``null`` (strict JSON's non-finite): -inf on reading - the objective of the
#: screen's auxiliary single-vehicle rows and the best before the first candidate.
HISTORY_ROW_SCORES = ("objective", "best")


def read_search_history(path) -> dict:
    """Read and check a search's ``history.json`` (:mod:`vbi_env.search.core`).

    A truncated file, another JSON type, or rows missing keys raise one
    ScenarioError naming the file and what is wrong; the file is never changed.
    Scores written as ``null`` (:data:`HISTORY_ROW_SCORES`, and ``info.objective``)
    come back as -inf; files of earlier versions with ``-Infinity`` read too.
    """
    import json
    import pathlib

    path = pathlib.Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(f"search history {path} cannot be read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"search history {path} is damaged (not JSON: {exc}); "
                            "use another --out or restore the file") from None
    top = Table(data, Where("", Origins(f"search history {path}")))
    top.string("method")
    top.integer("seed", ge=0)
    keys = top.get("keys", [])
    if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
        raise top.where.at("keys").error(keys, "a list of scenario keys")
    for row in top.tables("history"):
        row.integer("crossings", ge=1)
        for name in HISTORY_ROW_SCORES:
            if name not in row.data:
                raise row.where.at(name).missing("a number or null")
            row.data[name] = _score(row.where.at(name), row.data[name])
        row.number("wall_s")
        params = row.table("params")
        for k in keys:
            params.number(k)
        info = row.table("info")
        if "objective" in info.data:
            info.data["objective"] = _score(info.where.at("objective"), info.data["objective"])
    return data


def _score(w: Where, value) -> float:
    """A history score: a number (infinities allowed) or null (-inf)."""
    if value is None:
        return float("-inf")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        raise w.error(value, "a number or null")
    return float(value)


# ============================================================ other inputs
@contextlib.contextmanager
def env_errors():
    """Env and API arguments fail with a ValueError (gymnasium's convention), not
    the ScenarioError of the checks they reuse: the same one-line message."""
    try:
        yield
    except ScenarioError as exc:
        raise ValueError(str(exc)) from None


def env_count(name: str, value, minimum: int = 1) -> int:
    """An env/API count (``num_envs``): an int >= ``minimum``; ValueError naming the argument."""
    with env_errors():
        return integer(Where(name), value, ge=minimum)


def env_number(name: str, value, *, optional: bool = False, **bounds) -> float | None:
    """A finite env/API argument within bounds (None passes if ``optional``);
    ValueError naming the argument: ``max_accel = nan: expected a number > 0``."""
    if optional and value is None:
        return None
    with env_errors():
        return number(Where(name), value, **bounds)


def env_flag(name: str, value) -> bool:
    """An env/API switch (``randomize``): True or False (numpy's bool too); ValueError naming the argument."""
    with env_errors():
        return boolean(Where(name), bool(value) if isinstance(value, np.bool_) else value)


def env_seed(value, count: int | None = None):
    """A ``reset(seed=...)`` value: None or an int >= 0; with ``count`` (a vector env's
    members) also a list of ``count`` of them.  ValueError naming the seed."""
    if value is None:
        return None
    w = Where("seed")
    with env_errors():
        if count is not None and isinstance(value, (list, tuple, np.ndarray)):
            seeds = list(value)
            if len(seeds) != count:
                raise w.error(value, f"None, an integer >= 0 or a list of {count} of them (one per member)")
            return [integer(w.at(i), s, ge=0) for i, s in enumerate(seeds)]
        return integer(w, value, ge=0)


def env_options(options) -> None:
    """``reset(options=...)`` of an env that takes none: None or an empty mapping."""
    if options is None or (isinstance(options, Mapping) and not options):
        return
    if not isinstance(options, Mapping):
        raise ValueError(f"options = {_short_repr(options)}: expected None or a dict (this env takes no reset options)")
    raise ValueError(f"options.{next(iter(options))}: unknown key (this env takes no reset options)")


def path_argument(name: str, value, expected: str = "a file path (str or os.PathLike)", error=TypeError) -> str:
    """A non-empty str or PathLike argument, as a str; else ``error`` naming the
    argument and saying what was ``expected``."""
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise error(f"{name} = {_short_repr(value)}: expected {expected}")
    return str(value)


def output_path(name: str, value, **fields) -> str:
    """A path to write (``record_path``): a str or PathLike whose ``{field}``s are
    ``fields`` and whose nearest existing folder is a writable folder; ValueError
    / TypeError naming the argument."""
    text = path_argument(name, value)
    try:
        example = text.format(**fields)
    except (KeyError, IndexError, ValueError) as exc:
        allowed = ", ".join("{" + f + "}" for f in fields) or "none"
        raise ValueError(f"{name} = {_short_repr(text)}: bad placeholder ({exc!r}); allowed: {allowed}") from None
    parent = pathlib.Path(example).absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{name} = {_short_repr(text)}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{name} = {_short_repr(text)}: the folder {parent} is not writable")
    return text


def env_action(action, shape: tuple):
    """A finite float action array of ``shape``; ValueError otherwise."""
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"action = {_short_repr(action)}: expected a numeric array of shape {shape}") from None
    if a.size != math.prod(shape):
        raise ValueError(f"action = {_short_repr(action)}: expected shape {shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action = {_short_repr(action)}: expected finite values")
    return a.reshape(shape)
