"""The search space and the evaluation of candidates, shared by every search
driver (:func:`vbi_env.search.run_search`) and the search environments
(:mod:`vbi_env.envs.search` wraps these; nothing here knows about gymnasium).

The free parameters (which scenario keys and their bounds) come from the
scenario's ``[search]`` section; a candidate is the base
scenario with those keys overridden, simulated with
:func:`vbi_env.simulation.simulate_batch` on a process-wide bridge cache.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bridge import build_bridge
from ..cache import bridge_store
from ..errors import ScenarioError
from ..scenario import Scenario, get_key, load_scenario, rejected_value, with_overrides
from ..simulation import assemble, bridge_cache_key, simulate_batch, static_envelope, vehicle_models

__all__ = ["SearchSpace", "BudgetExhausted", "shared_bridges", "get_bridge", "fixed_reference", "prepare_base",
           "params_to_scenario", "candidate_summary", "evaluate_params"]


#: Lower speed bound (km/h) of the default search space.
DEFAULT_MIN_SPEED_KMH = 10.0
#: Entry time range (s) of the default search space (every vehicle but the first).
DEFAULT_ENTRY_RANGE_S = (0.0, 3.0)


class BudgetExhausted(Exception):
    """Raised by an evaluator once its crossing budget is used up (stops RL training loops)."""


@dataclass(frozen=True)
class SearchSpace:
    """The free parameters of a search: dotted scenario keys and bounds
    (physical units, km/h for speeds, s for entry times)."""

    keys: tuple
    low: np.ndarray
    high: np.ndarray
    objective: str = "daf"
    effects: tuple = ()

    @property
    def dim(self) -> int:
        return len(self.keys)

    @classmethod
    def from_scenario(cls, sc: Scenario) -> "SearchSpace":
        """``[search.params]`` if given, else every vehicle speed in
        [10 km/h, its type's maximum] and every entry time but the first in
        [0, 3] s."""
        if sc.search.params:
            keys = tuple(p.key for p in sc.search.params)
            low = np.array([p.low for p in sc.search.params], float)
            high = np.array([p.high for p in sc.search.params], float)
            for i, k in enumerate(keys):      # fail early on a key the scenario lacks
                at = sc.origins.locate(f"search.params.{i}.key")
                at = f"{at}: " if at else ""
                if not k.startswith("search."):
                    try:
                        get_key(sc.raw, k)
                    except ScenarioError:
                        if not (k.startswith("vehicles.") and k.endswith((".speed_kmh", ".entry_time"))):
                            raise ScenarioError(f"{at}search.params.{i}.key = {k!r} is not in the scenario") from None
                for end, x in (("low", low[i]), ("high", high[i])):     # ... or a bound it rejects
                    why = rejected_value(sc, k, float(x))
                    if why:
                        raise ScenarioError(f"{at}search.params.{i}.{end} = {float(x):g} for {k}: "
                                            f"the scenario rejects it: {why}")
        else:
            keys, low, high = [], [], []
            for i, m in enumerate(vehicle_models(sc)):
                keys.append(f"vehicles.{i}.speed_kmh")
                low.append(DEFAULT_MIN_SPEED_KMH)
                high.append(max(m.max_speed_mps * 3.6, DEFAULT_MIN_SPEED_KMH + 1.0))
            for i in range(1, len(sc.vehicles)):
                keys.append(f"vehicles.{i}.entry_time")
                low.append(DEFAULT_ENTRY_RANGE_S[0])
                high.append(DEFAULT_ENTRY_RANGE_S[1])
            keys, low, high = tuple(keys), np.array(low, float), np.array(high, float)
        if not keys:
            raise ScenarioError("the search space is empty (no [search.params] and no vehicles)")
        return cls(keys, low, high, sc.search.objective, tuple(sc.search.effects))

    def to_physical(self, action) -> np.ndarray:
        """Action in [-1, 1]^d (clipped) -> physical parameters, linearly."""
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        return self.low + 0.5 * (a + 1.0) * (self.high - self.low)

    def from_unit(self, u) -> np.ndarray:
        """[0, 1]^d -> physical."""
        return self.low + np.clip(np.asarray(u, float), 0.0, 1.0) * (self.high - self.low)

    def to_action(self, x_physical) -> np.ndarray:
        """Physical parameters -> action in [-1, 1]^d (inverse of :meth:`to_physical`)."""
        return 2.0 * (np.asarray(x_physical, float) - self.low) / (self.high - self.low) - 1.0


def shared_bridges() -> dict:
    """The process-wide bridge cache (pass as ``bridges=`` to simulate_batch),
    keyed by :func:`vbi_env.simulation.bridge_cache_key`: a built bridge also
    keeps its sampled tables, so every later crossing on it reuses them."""
    return bridge_store()


def get_bridge(sc: Scenario):
    """The scenario's bridge from :func:`shared_bridges` (built on first use)."""
    bridges = shared_bridges()
    key = bridge_cache_key(sc)
    if key not in bridges:
        bridges[key] = build_bridge(sc.bridge_config, sc.base_dir)
    return bridges[key]


def fixed_reference(sc: Scenario) -> dict:
    """The fixed reference static extreme per effect for the ``peak``
    objective: ``search.reference_static`` if the scenario has it, else the
    static design envelope (:func:`vbi_env.simulation.static_envelope`) of the
    base scenario, computed once."""
    system = assemble([sc], bridge=get_bridge(sc))
    env = static_envelope(system, 0)
    ref = {e.name: float(v) for e, v in zip(system.effects, env)}
    if sc.search.reference_static:
        ref.update({k: float(v) for k, v in sc.search.reference_static.items()})
    return ref


def prepare_base(sc: Scenario | str, overrides: dict | None = None) -> Scenario:
    """Load (if a path) and apply overrides; pin ``search.reference_static``
    to the base scenario's envelope so ``peak`` uses one fixed reference for
    every candidate (and a dumped candidate replays the same objective)."""
    if not isinstance(sc, Scenario):
        sc = load_scenario(sc, overrides)
    elif overrides:
        sc = with_overrides(sc, overrides)
    return with_overrides(sc, {"search.reference_static": fixed_reference(sc)})


def params_to_scenario(base: Scenario, x_physical, space: SearchSpace | None = None) -> Scenario:
    """The candidate scenario: ``base`` with the free keys set to ``x_physical``."""
    space = space or SearchSpace.from_scenario(base)
    x = np.asarray(x_physical, float).reshape(-1)
    if x.size != space.dim:
        raise ValueError(f"expected {space.dim} parameters {space.keys}, got {x.size}")
    return with_overrides(base, {k: float(v) for k, v in zip(space.keys, x)})


def candidate_summary(result: dict, space: SearchSpace, x_physical) -> dict:
    """Objective and its parts for one simulated candidate (JSON-able) from
    its ``vbi run --json`` dict (:meth:`Result.to_dict`)."""
    effects = result["effects"]
    chosen = [e for e in effects if not space.effects or e["name"] in space.effects]
    dafs = [e["daf"] for e in chosen if e["daf"] is not None]
    peaks = [e["peak"] for e in chosen if e["peak"] is not None]
    obj = result["objective"]
    return {
        "objective": 0.0 if obj is None else float(obj),
        "objective_name": space.objective,
        "daf": max(dafs) if dafs else None,
        "peak": max(peaks) if peaks else None,
        "daf_per_effect": {e["name"]: e["daf"] for e in effects},
        "peak_per_effect": {e["name"]: e["peak"] for e in effects},
        "params": {k: float(v) for k, v in zip(space.keys, np.asarray(x_physical, float))},
        "lift_off": bool(result["lift_off"]),
    }


def evaluate_params(base: Scenario, space: SearchSpace, X, bridges: dict | None = None, executor=None,
                    backend: str = "cpu"):
    """Simulate the candidates ``X`` (n, d) in ONE :func:`simulate_batch`
    call on ``backend`` (or through ``executor``, :mod:`vbi_env.executors`);
    returns ``(summaries, scenarios)``."""
    X = np.atleast_2d(np.asarray(X, float))
    scenarios = [params_to_scenario(base, x, space) for x in X]
    if executor is not None:
        rows = executor.map(scenarios)
    else:
        rows = [r.to_dict() for r in simulate_batch(
            scenarios, record_history=False, bridges=shared_bridges() if bridges is None else bridges,
            backend=backend)]
    return [candidate_summary(r, space, x) for r, x in zip(rows, X)], scenarios
