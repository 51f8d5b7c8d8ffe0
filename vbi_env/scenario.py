"""Scenario files: loading, strict validation, overrides (interface.md).

A scenario is one crossing: bridge, road, vehicles, effects, solver and an
optional search space.  :func:`load_scenario` reads a TOML file,
:func:`scenario_from_dict` validates a mapping; both return a frozen
:class:`Scenario` with SI units.  Unknown keys are errors naming the key and
its line in the file; bad values raise :class:`~vbi_env.errors.ScenarioError`.
"""
from __future__ import annotations

import copy
import math
import pathlib
import re
import tomllib
import warnings
from dataclasses import dataclass, field

from .bridge.base import EFFECT_KINDS
from .errors import ScenarioError
from .tomlio import read_toml

TOP_KEYS = {"name", "free_vibration", "bridge", "road", "solver", "vehicles", "search", "effects", "description"}
ROAD_KEYS = {"profile", "class", "seed", "tracks", "file", "approach_length", "bumps", "n_waves", "track_spacing",
             "band"}
SOLVER_KEYS = {"dt", "contact", "friction", "friction_velocity", "n_iter"}
VEHICLE_COMMON = {"type", "speed_kmh", "speed_mps", "entry_time", "direction", "lateral_position", "gap_m", "params"}
#: ``vehicles.N.params.<path>``: everything after ``params.`` is one key (a dotted path into the vehicle data)
_PARAMS_KEY = re.compile(r"vehicles\.(\d+)\.params\.(.+)")
#: vehicle keys of which setting one drops the other (a --set or sweep replaces the scenario's choice)
_EXCLUSIVE = {"speed_kmh": "speed_mps", "speed_mps": "speed_kmh", "entry_time": "gap_m", "gap_m": "entry_time"}
EFFECT_KEYS = {"name", "kind", "x", "y"}
SEARCH_KEYS = {"objective", "effects", "params", "reference_static"}
PARAM_KEYS = {"key", "low", "high"}
OBJECTIVES = ("daf", "peak")


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of a scenario.

    ``params`` are the type-specific keys (e.g. ``force`` for ``type = "force"``)
    merged with the vehicle's ``params`` table: for a multibody vehicle, dotted
    paths into its data file (``"tyres.rear.k_t"``).  ``gap_m`` (a platoon
    follower) is the clear gap from the previous vehicle's last axle to this
    front axle when this vehicle enters; the entry time then follows from the
    leader's length and speed (:func:`vbi_env.simulation.entry_times_s`) and
    ``entry_time_s`` is unused.
    """

    type: str
    speed_mps: float
    entry_time_s: float = 0.0
    direction: int = 1
    lateral_position_m: float | None = None
    params: dict = field(default_factory=dict)
    gap_m: float | None = None


@dataclass(frozen=True)
class SearchParam:
    key: str
    low: float
    high: float


@dataclass(frozen=True)
class SearchSpec:
    objective: str = "daf"
    effects: tuple = ()
    params: tuple = ()
    reference_static: dict | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated crossing.  ``raw`` is the (overridden) TOML mapping, so a
    scenario can be written back (:func:`dump_scenario`) and replayed."""

    name: str
    raw: dict
    base_dir: pathlib.Path
    source: pathlib.Path | None
    free_vibration_s: float
    bridge: dict
    road: dict
    approach_length_m: float
    dt_s: float
    contact: str
    friction: str
    friction_velocity_mps: float
    n_iter: int
    vehicles: tuple
    effects: tuple          # tuple of dicts (name, kind, x, y); empty = defaults
    search: SearchSpec


# ------------------------------------------------------------------- helpers
def _line_of(text: str | None, key: str) -> str:
    if not text:
        return ""
    pat = re.compile(rf"^\s*\"?{re.escape(key)}\"?\s*=", re.M)
    m = pat.search(text)
    return f" (line {text.count(chr(10), 0, m.start()) + 1})" if m else ""


def _check_keys(table: dict, allowed: set, where: str, text: str | None):
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"unknown key '{where}{key}'{_line_of(text, key)}")


def _number(value, where: str, *, positive=False, nonneg=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where} = {value!r} must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{where} = {value!r} must be finite")
    if positive and v <= 0:
        raise ScenarioError(f"{where} = {value!r} must be positive")
    if nonneg and v < 0:
        raise ScenarioError(f"{where} = {value!r} must not be negative")
    if integer:
        if v != int(v):
            raise ScenarioError(f"{where} = {value!r} must be an integer")
        return int(v)
    return v


def _table(value, where: str) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} must be a table")
    return value


def _array_of_tables(value, where: str) -> list:
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ScenarioError(f"{where} must be an array of tables ([[{where}]])")
    return value


# --------------------------------------------------------------- overrides
def parse_value(text: str):
    """A ``--set`` value: TOML syntax (numbers, booleans, arrays, quoted
    strings), else the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _params_table(raw: dict, dotted: str, create: bool):
    """For ``vehicles.N.params.<path>``: (that vehicle's params table, path), else None."""
    m = _PARAMS_KEY.fullmatch(dotted)
    if not m:
        return None
    vehicles = raw.get("vehicles", [])
    i = int(m.group(1))
    if not isinstance(vehicles, list) or i >= len(vehicles) or not isinstance(vehicles[i], dict):
        raise ScenarioError(f"{dotted}: the scenario has no vehicle {i}")
    table = vehicles[i].setdefault("params", {}) if create else vehicles[i].get("params", {})
    return _table(table, f"vehicles.{i}.params"), m.group(2)


def set_key(raw: dict, dotted: str, value) -> None:
    """Set ``raw[a][b][0][c] = value`` for ``dotted = "a.b.0.c"`` in place.

    ``vehicles.N.params.<path>`` sets the key ``"<path>"`` of that vehicle's
    ``params`` table (the path, dots and all, is one key)."""
    found = _params_table(raw, dotted, create=True)
    if found:
        table, path = found
        table[path] = value
        return
    parts = dotted.split(".")
    node = raw
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(node, list):
            try:
                node = node[int(part)]
            except (ValueError, IndexError):
                raise ScenarioError(f"--set {dotted}: no list element {part!r}") from None
            continue
        if part not in node:
            node[part] = [] if nxt.isdigit() else {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = value
        except (ValueError, IndexError):
            raise ScenarioError(f"--set {dotted}: no list element {last!r}") from None
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(f"--set {dotted}: {parts[-2]!r} is not a table")


def get_key(raw: dict, dotted: str):
    """The value of a dotted key; a vehicle's ``params.<path>`` that the
    scenario does not set is read from the vehicle's data file."""
    found = _params_table(raw, dotted, create=False)
    if found:
        table, path = found
        flat = _flat_params(table)
        if path in flat:
            return flat[path]
        from .vehicles import data_value, vehicle_file

        vehicle = raw["vehicles"][int(_PARAMS_KEY.fullmatch(dotted).group(1))]
        file = vehicle_file(str(vehicle.get("type", "")))
        if file is None:
            raise ScenarioError(f"scenario has no key {dotted!r}")
        return data_value(read_toml(file, "vehicle file")[0], path, f"vehicle {file.stem!r}")
    node = raw
    for part in dotted.split("."):
        try:
            node = node[int(part)] if isinstance(node, list) else node[part]
        except (KeyError, IndexError, ValueError):
            raise ScenarioError(f"scenario has no key {dotted!r}") from None
    return node


def with_overrides(sc: "Scenario", overrides: dict) -> "Scenario":
    """A new scenario with dotted-key overrides ``{"vehicles.0.speed_kmh": 80}``."""
    raw = copy.deepcopy(sc.raw)
    apply_overrides(raw, overrides)
    return scenario_from_dict(raw, base_dir=sc.base_dir, source=sc.source)


def apply_overrides(raw: dict, overrides: dict) -> None:
    """Apply dotted-key overrides in place.  Setting one of a vehicle's
    ``speed_kmh`` / ``speed_mps`` drops the other, and so does setting one of
    ``entry_time`` / ``gap_m``; a value of None deletes the key."""
    for key, value in (overrides or {}).items():
        set_key(raw, key, value)
        head, _, last = key.rpartition(".")
        if value is not None and re.fullmatch(r"vehicles\.\d+", head) and last in _EXCLUSIVE:
            set_key(raw, f"{head}.{_EXCLUSIVE[last]}", None)
    _drop_none(raw)


def _drop_none(node):
    if isinstance(node, dict):
        for k in [k for k, v in node.items() if v is None]:
            del node[k]
        for v in node.values():
            _drop_none(v)
    elif isinstance(node, list):
        for v in node:
            _drop_none(v)


# ------------------------------------------------------------------ loading
def load_scenario(path, overrides: dict | None = None) -> Scenario:
    """Read and validate a scenario TOML file (paths inside are relative to
    its folder); ``overrides`` maps dotted keys to values (as ``--set``)."""
    path = pathlib.Path(path)
    raw, text = read_toml(path, "scenario file")
    apply_overrides(raw, overrides)
    return scenario_from_dict(raw, base_dir=path.parent, source=path, text=text)


def _resolve_bridge(raw_bridge: dict, base_dir: pathlib.Path) -> dict:
    """Inline bridge keys merged over a bridge file (``file = ...``) for
    beam/plate bridges; ``modal`` keeps ``file`` (its data file)."""
    cfg = dict(raw_bridge)
    if cfg.get("model") == "modal" or "file" not in cfg:
        return cfg
    data, _ = read_toml(base_dir / cfg.pop("file"), "bridge.file")
    data = data.get("bridge", data)
    data.update(cfg)
    return data


def scenario_from_dict(raw: dict, base_dir=".", source=None, text: str | None = None) -> Scenario:
    """Validate a scenario mapping (as read from TOML)."""
    raw = copy.deepcopy(raw)
    base_dir = pathlib.Path(base_dir)
    _check_keys(raw, TOP_KEYS, "", text)
    name = str(raw.get("name", source.stem if source else "scenario"))
    free_vib = _number(raw.get("free_vibration", 1.0), "free_vibration", nonneg=True)

    bridge = _table(raw.get("bridge"), "bridge") if "bridge" in raw else None
    if bridge is None:
        raise ScenarioError("the scenario has no [bridge] table")
    bridge = _resolve_bridge(bridge, base_dir)
    model = bridge.get("model", "beam")
    if model not in ("beam", "plate", "modal"):
        raise ScenarioError(f"bridge.model = {model!r} must be 'beam', 'plate' or 'modal'")
    bridge.setdefault("model", model)

    road = dict(_table(raw.get("road", {}), "road"))
    _check_keys(road, ROAD_KEYS, "road.", text)
    approach = _number(road.pop("approach_length", 50.0), "road.approach_length", nonneg=True)
    for i, bump in enumerate(_array_of_tables(road.get("bumps", []), "road.bumps")):
        _check_keys(bump, {"x", "length", "height"}, f"road.bumps.{i}.", text)

    solver = _table(raw.get("solver", {}), "solver")
    _check_keys(solver, SOLVER_KEYS, "solver.", text)
    dt = _number(solver.get("dt", 0.001), "solver.dt", positive=True)
    if dt > 0.05:
        raise ScenarioError(f"solver.dt = {dt} s is too large (at most 0.05 s; 0.001 s is typical)")
    contact = solver.get("contact", "unilateral")
    if contact not in ("unilateral", "bilateral"):
        raise ScenarioError(f"solver.contact = {contact!r} must be 'unilateral' or 'bilateral'")
    friction = solver.get("friction", "smooth")
    if friction not in ("smooth", "none"):
        raise ScenarioError(f"solver.friction = {friction!r} must be 'smooth' or 'none'")
    v_reg = _number(solver.get("friction_velocity", 0.01), "solver.friction_velocity", positive=True)
    n_iter = _number(solver.get("n_iter", 3), "solver.n_iter", integer=True, positive=True)

    vehicles = []
    vlist = _array_of_tables(raw.get("vehicles", []), "vehicles")
    if not vlist:
        raise ScenarioError("the scenario has no [[vehicles]]")
    for i, v in enumerate(vlist):
        where = f"vehicles.{i}"
        if "type" not in v:
            raise ScenarioError(f"{where}.type is missing")
        if ("speed_kmh" in v) == ("speed_mps" in v):
            raise ScenarioError(f"{where}: give exactly one of speed_kmh or speed_mps")
        speed = (_number(v["speed_kmh"], f"{where}.speed_kmh") / 3.6 if "speed_kmh" in v
                 else _number(v["speed_mps"], f"{where}.speed_mps"))
        if speed <= 0:
            shown = v.get("speed_kmh", v.get("speed_mps"))
            key = "speed_kmh" if "speed_kmh" in v else "speed_mps"
            raise ScenarioError(f"{where}.{key} = {shown} must be positive")
        gap = _gap(v, where, i)
        leader = vehicles[-1] if gap is not None else None
        direction = _number(v.get("direction", leader.direction if leader else 1), f"{where}.direction", integer=True)
        if direction not in (1, -1):
            raise ScenarioError(f"{where}.direction = {direction} must be +1 or -1")
        if leader and direction != leader.direction:
            raise ScenarioError(f"{where}.direction = {direction}: a vehicle placed by gap_m follows its leader "
                                f"(vehicles.{i - 1}, direction {leader.direction})")
        lat = v.get("lateral_position")
        if lat is not None:
            lat = _number(lat, f"{where}.lateral_position")
        elif leader:
            lat = leader.lateral_position_m
        params = {k: val for k, val in v.items() if k not in VEHICLE_COMMON}
        params.update(_flat_params(_table(v.get("params", {}), f"{where}.params")))
        vehicles.append(VehicleSpec(str(v["type"]), speed, _number(v.get("entry_time", 0.0), f"{where}.entry_time"),
                                    direction, lat, params, gap))

    effects = []
    for i, e in enumerate(_array_of_tables(raw.get("effects", []), "effects")):
        _check_keys(e, EFFECT_KEYS, f"effects.{i}.", text)
        if e.get("kind") not in EFFECT_KINDS:
            raise ScenarioError(f"effects.{i}.kind = {e.get('kind')!r} must be one of {', '.join(EFFECT_KINDS)}")
        if "x" not in e:
            raise ScenarioError(f"effects.{i}.x is missing")
        effects.append({"name": str(e.get("name", f"{e['kind']}_{i}")), "kind": e["kind"],
                        "x": _number(e["x"], f"effects.{i}.x"), "y": _number(e.get("y", 0.0), f"effects.{i}.y")})
    names = [e["name"] for e in effects]
    if len(set(names)) != len(names):
        raise ScenarioError("effects.*.name must be unique")

    search = _parse_search(raw.get("search"), text, names)
    return Scenario(name, raw, base_dir, pathlib.Path(source) if source else None, free_vib, bridge, road,
                    approach, dt, contact, friction, v_reg, n_iter, tuple(vehicles), tuple(effects), search)


def _gap(v: dict, where: str, i: int) -> float | None:
    """``gap_m`` of a platoon follower (m, >= 0), or None."""
    if "gap_m" not in v:
        return None
    if "entry_time" in v:
        raise ScenarioError(f"{where}: give entry_time or gap_m, not both")
    if i == 0:
        raise ScenarioError(f"{where}.gap_m: the first vehicle has no leader to follow")
    return _number(v["gap_m"], f"{where}.gap_m", nonneg=True)


def _flat_params(table: dict, prefix: str = "") -> dict:
    """A vehicle's ``params`` table with nested tables flattened to dotted
    keys: ``{"tyres": {"rear": {"k_t": 1}}}`` -> ``{"tyres.rear.k_t": 1}``."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flat_params(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _parse_search(table, text, effect_names) -> SearchSpec:
    if table is None:
        return SearchSpec()
    table = _table(table, "search")
    _check_keys(table, SEARCH_KEYS, "search.", text)
    objective = table.get("objective", "daf")
    if objective not in OBJECTIVES:
        raise ScenarioError(f"search.objective = {objective!r} must be 'daf' or 'peak'")
    effects = tuple(str(e) for e in table.get("effects", ()))
    params = []
    for i, p in enumerate(_array_of_tables(table.get("params", []), "search.params")):
        _check_keys(p, PARAM_KEYS, f"search.params.{i}.", text)
        if "key" not in p:
            raise ScenarioError(f"search.params.{i}.key is missing")
        low = _number(p.get("low"), f"search.params.{i}.low")
        high = _number(p.get("high"), f"search.params.{i}.high")
        if not high > low:
            raise ScenarioError(f"search.params.{i}: high = {high} must exceed low = {low}")
        params.append(SearchParam(str(p["key"]), low, high))
    ref = table.get("reference_static")
    if ref is not None and not isinstance(ref, dict):
        raise ScenarioError("search.reference_static must be a table effect name -> static extreme")
    return SearchSpec(objective, effects, tuple(params), ref)


def dump_scenario(sc: Scenario, path) -> pathlib.Path:
    """Write ``sc.raw`` as TOML with file paths made absolute, so the copy
    replays from any folder.  Written atomically (temp file + rename)."""
    import tomli_w

    raw = copy.deepcopy(sc.raw)
    bridge = raw.get("bridge", {})
    if "file" in bridge:
        bridge["file"] = str((sc.base_dir / bridge["file"]).resolve())
    road = raw.get("road", {})
    if "file" in road:
        road["file"] = str((sc.base_dir / road["file"]).resolve())
    for v in raw.get("vehicles", []):
        t = v.get("type", "")
        if t.endswith(".toml"):
            v["type"] = str((sc.base_dir / t).resolve())
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(tomli_w.dumps(raw), encoding="utf-8")
    tmp.replace(path)
    return path


def warn_speed(sc: Scenario, vehicle_models) -> None:
    """Warn (stderr) when a vehicle is faster than its type's maximum."""
    for i, (spec, model) in enumerate(zip(sc.vehicles, vehicle_models)):
        if spec.speed_mps > model.max_speed_mps * (1 + 1e-9):
            warnings.warn(f"vehicles.{i}: {spec.speed_mps * 3.6:.1f} km/h exceeds the maximum "
                          f"{model.max_speed_mps * 3.6:.0f} km/h of {model.name}", stacklevel=2)
