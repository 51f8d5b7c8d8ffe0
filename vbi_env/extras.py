"""Optional dependencies, imported only where a feature needs them.

A crossing needs only the core dependencies.  The rest come with extras::

    pip install "vbi_env[rl]"           # gymnasium, stable-baselines3, torch: the envs, --method ppo|sac
    pip install "vbi_env[search]"       # cma, optuna: --method cmaes|bo
    pip install "vbi_env[viz]"          # rerun-sdk: --record, vbi_env.record
    pip install "vbi_env[distributed]"  # ray: --executor ray
    pip install "vbi_env[opensees]"     # openseespy, ospgrillage: bridge.model = "opensees"
    pip install "vbi_env[cuda]"         # numba-cuda: simulate_batch(..., backend="cuda"), --backend cuda

Code that needs one of these modules gets it through :func:`require`, so a
missing extra is one line naming it (``vbi`` exits with status 2) rather than
a traceback from deep inside a search or a recording.
"""
from __future__ import annotations

import importlib
from types import ModuleType

from .errors import ScenarioError

__all__ = ["EXTRAS", "MissingExtraError", "require"]

#: The modules each extra provides (import names).
EXTRAS = {
    "rl": ("gymnasium", "stable_baselines3", "torch"),
    "search": ("cma", "optuna"),
    "viz": ("rerun",),
    "distributed": ("ray",),
    "opensees": ("openseespy", "ospgrillage"),
    "cuda": ("numba_cuda",),
}


class MissingExtraError(ScenarioError):
    """A feature needs an optional dependency that is not installed."""


def require(extra: str, module_name: str, feature: str | None = None) -> ModuleType:
    """Import ``module_name``, which the optional extra ``extra`` installs.

    Parameters
    ----------
    extra : str
        The extra that provides the module (a key of :data:`EXTRAS`).
    module_name : str
        The module to import, e.g. ``"cma"`` or ``"rerun.blueprint"``.
    feature : str, optional
        What needs it, for the message (e.g. ``"--method cmaes"``); default
        the module's name.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingExtraError
        (a :class:`~vbi_env.errors.ScenarioError`) when the module cannot be
        imported: one line naming the extra and the command that installs it.
    """
    if extra not in EXTRAS:
        raise ValueError(f"extra = {extra!r}: expected one of {', '.join(EXTRAS)}")
    try:
        return importlib.import_module(module_name)
    except (ImportError, RuntimeError) as exc:     # RuntimeError: a binary module that cannot load
        root = module_name.partition(".")[0]
        raise MissingExtraError(f"{feature or root} needs the optional extra '{extra}': "
                                f"pip install 'vbi_env[{extra}]' ({exc})") from exc
