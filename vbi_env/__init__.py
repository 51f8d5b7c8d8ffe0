"""vbi_env: vehicle-bridge interaction simulation and worst-case crossing search.

Public API::

    import vbi_env
    sc = vbi_env.load_scenario("asvej_scania_goldhofer")     # a file path, or a packaged scenario's name
    result = vbi_env.simulate(sc)
    batch = vbi_env.simulate_batch([sc, vbi_env.with_overrides(sc, {"vehicles.0.speed_kmh": 80})])

The gymnasium environments ``vbi_env/Crossing-v0`` and
``vbi_env/ScenarioSearch-v0`` are registered with gymnasium (extra ``[rl]``)
as soon as both are imported, in either order.  ``import vbi_env`` itself
loads neither gymnasium nor numba: they load when first needed.
"""
from __future__ import annotations

__version__ = "0.2.0"

from .cache import configure_numba_cache

configure_numba_cache()             # before any jitted module is imported

from . import registration  # noqa: E402
from .errors import DivergenceError, ScenarioError  # noqa: E402
from .scenario import Scenario, dump_scenario, load_scenario, scenario_from_dict, with_overrides  # noqa: E402

__all__ = ["load_scenario", "scenario_from_dict", "with_overrides", "dump_scenario", "simulate",
           "simulate_batch", "record", "Scenario", "ScenarioError", "DivergenceError"]


def simulate(sc, record_history: bool = True, bridge=None):
    """Simulate one crossing.

    Parameters
    ----------
    sc : Scenario
        The crossing (from :func:`load_scenario` or :func:`scenario_from_dict`).
    record_history : bool
        Keep the sampled time histories (effects, wheel forces, states) in
        ``Result.history``; needed by :func:`record` and ``vbi run --csv``.
    bridge : optional
        A prebuilt bridge to reuse; by default the process-wide bridge store
        builds it once per configuration.

    Returns
    -------
    Result
        Per effect the static and dynamic extremes and the DAF (SI units), the
        objective, the wheel-force extremes (N) and the lift-off flag.

    Raises
    ------
    ScenarioError
        Bad input; :class:`DivergenceError` if the integration blows up.
    """
    from .simulation import simulate as _simulate

    return _simulate(sc, record_history=record_history, bridge=bridge)


def simulate_batch(scenarios, record_history: bool = False, bridges=None, progress: bool = False,
                   backend: str = "cpu"):
    """Simulate many crossings, batching compatible ones into one integration.

    Crossings that differ only in speeds, entry times, speed profiles or roads
    share one batched integration; others are integrated group by group.  Each
    result is bit-identical to :func:`simulate` of the same scenario.

    Parameters
    ----------
    scenarios : list of Scenario
        The crossings.
    record_history : bool
        Keep each result's time histories (memory grows with the batch).
    bridges : dict, optional
        A bridge cache keyed by configuration (default: the process-wide store).
    progress : bool
        Show a progress bar over the groups on stderr.
    backend : {"cpu", "cuda"}
        ``"cpu"``: the CPU kernels on every core.  ``"cuda"``: one GPU thread
        per crossing (needs the ``[cuda]`` extra and a CUDA device); the
        same results as ``"cpu"``, worth it from thousands of crossings on.

    Returns
    -------
    list of Result
        In input order.

    Raises
    ------
    ScenarioError
        Bad input, an unknown ``backend``, or ``backend="cuda"`` where
        numba-cuda or a device is missing (one line saying which).
    """
    from .simulation import simulate_batch as _simulate_batch

    return _simulate_batch(scenarios, record_history=record_history, bridges=bridges, progress=progress,
                           backend=backend)


def record(result, path, spawn: bool = False):
    """Write a rerun recording (``.rrd``) of a simulated crossing; needs the ``[viz]`` extra.

    Parameters
    ----------
    result : Result
        A crossing simulated with ``record_history=True``.
    path : str or os.PathLike
        The ``.rrd`` file to write.
    spawn : bool
        Also open the rerun viewer.

    Returns
    -------
    pathlib.Path
        The file written.  The entities are listed in the docs (Outputs).
    """
    from .recording import record as _record

    return _record(result, path, spawn=spawn)


def _register_search_methods() -> None:
    """The RL search drivers live above the envs they train on; the search
    layer knows them only by these entry points."""
    from .search import register_method

    for name in ("ppo", "sac"):
        register_method(name, f"vbi_env.envs.rl_search:{name}_search")


registration.register_when_imported()
_register_search_methods()
