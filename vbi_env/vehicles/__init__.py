"""Vehicles as data (model-spec section 2).

* :func:`load_vehicle` - a built-in type (``"scania-48t"``, ``"goldhofer-106t"``,
  ``"force"``, ``"mass"``, ``"sprung-mass"``) or a vehicle TOML file (schema in
  :mod:`vbi_env.vehicles.assembly`) -> :class:`VehicleModel`.
* :func:`natural_frequencies_hz`, :func:`describe_vehicle` - what ``vbi vehicle`` prints.
"""
from __future__ import annotations

import pathlib

import numpy as np
import scipy.linalg

from ..errors import ScenarioError
from ..tomlio import read_toml
from ..validation import Origins
from .assembly import assemble, assemble_spec
from .schema import parse_vehicle
from .model import VehicleModel
from .simple import BUILDERS as _SIMPLE, build_simple

__all__ = ["VehicleModel", "load_vehicle", "builtin_vehicle_names", "natural_frequencies_hz",
           "describe_vehicle", "assemble"]

DATA_DIR = pathlib.Path(__file__).resolve().parent.parent / "data" / "vehicles"


def _data_file_names() -> tuple:
    return tuple(sorted(p.stem for p in DATA_DIR.glob("*.toml")))


def builtin_vehicle_names() -> tuple:
    """Names accepted by :func:`load_vehicle` besides file paths."""
    return _data_file_names() + tuple(_SIMPLE)


def _looks_like_path(type_or_path: str) -> bool:
    return type_or_path.endswith(".toml") or "/" in type_or_path or "\\" in type_or_path


def _load_file(path: pathlib.Path, params: dict | None) -> VehicleModel:
    if params:
        raise ScenarioError(f"vehicle {path.stem!r} takes no parameters (got {', '.join(map(repr, params))}); "
                            "edit its data file instead")
    data, text = read_toml(path, "vehicle file")
    return assemble_spec(parse_vehicle(data, path.stem, origins=Origins.from_toml(path, text)))


def load_vehicle(type_or_path: str, params: dict | None = None,
                 base_dir: pathlib.Path | None = None) -> VehicleModel:
    """Build a vehicle.

    Parameters
    ----------
    type_or_path : a built-in name (:func:`builtin_vehicle_names`) or the path
        of a vehicle TOML file, relative to ``base_dir``
    params : parameters of the simple vehicles (see :mod:`.simple`); must be
        empty for the multibody vehicles
    base_dir : folder that relative paths refer to (default: the current directory)

    Raises ScenarioError for an unknown type, a missing or invalid file, or a
    bad or unknown parameter, naming it.
    """
    if not isinstance(type_or_path, str) or not type_or_path:
        raise ScenarioError(f"vehicle type must be a non-empty string, got {type_or_path!r}")
    if type_or_path in _SIMPLE:
        return build_simple(type_or_path, params)
    if type_or_path in _data_file_names():
        return _load_file(DATA_DIR / f"{type_or_path}.toml", params)
    if _looks_like_path(type_or_path):
        path = pathlib.Path(type_or_path)
        if not path.is_absolute():
            path = pathlib.Path(base_dir or pathlib.Path.cwd()) / path
        return _load_file(path, params)
    raise ScenarioError(f"unknown vehicle type {type_or_path!r} (built-in: {', '.join(builtin_vehicle_names())}; "
                        "or give the path of a vehicle .toml file)")


def natural_frequencies_hz(model: VehicleModel) -> np.ndarray:
    """Undamped natural frequencies (Hz, ascending) of the linear vehicle on rigid ground.

    Dashpots and friction are left out: ``K phi = omega^2 M phi`` with
    ``K = model.stiffness_matrix()`` (springs plus tyres on a rigid road).
    """
    if model.n_dof == 0:
        return np.zeros(0)
    eigvals = scipy.linalg.eigh(model.stiffness_matrix(), model.mass_matrix, eigvals_only=True)
    return np.sqrt(np.clip(eigvals, 0.0, None)) / (2.0 * np.pi)


def describe_vehicle(model: VehicleModel) -> dict:
    """JSON-ready summary used by ``vbi vehicle --json``.

    Keys: name, n_dof, n_wheels, total_mass_kg, max_speed_kmh, axle_loads_kg,
    hinge_loads_kg, frequencies_hz.
    """
    return {
        "name": model.name,
        "n_dof": model.n_dof,
        "n_wheels": model.n_wheels,
        "total_mass_kg": float(model.total_mass_kg),
        "max_speed_kmh": float(model.max_speed_mps * 3.6),
        "axle_loads_kg": {k: float(v) for k, v in model.axle_loads_kg.items()},
        "hinge_loads_kg": {k: float(v) for k, v in model.hinge_loads_kg.items()},
        "frequencies_hz": [float(f) for f in natural_frequencies_hz(model)],
    }
