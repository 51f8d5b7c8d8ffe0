"""``vbi_env/ScenarioSearch-v0``: one step = one whole crossing.

The search space (which scenario keys are free and their bounds) comes from
the scenario's ``[search]`` section (interface.md).  Everything here is
mapping and bookkeeping; the crossing itself is :func:`vbi_env.simulate_batch`.
"""
from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ScenarioError
from ..scenario import Scenario, get_key, load_scenario, with_overrides
from ..simulation import bridge_cache_key
from ..validation import env_action

DEFAULT_MIN_SPEED_KMH = 10.0


class BudgetExhausted(Exception):
    """Raised by an evaluator once its crossing budget is used up (stops RL training loops)."""

DEFAULT_ENTRY_RANGE_S = (0.0, 3.0)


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
            for k in keys:      # fail early on a key the scenario lacks
                if not k.startswith("search."):
                    try:
                        get_key(sc.raw, k)
                    except ScenarioError:
                        if not (k.startswith("vehicles.") and k.endswith((".speed_kmh", ".entry_time"))):
                            raise ScenarioError(f"search.params key {k!r} is not in the scenario") from None
        else:
            from ..simulation import vehicle_models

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
        return 2.0 * (np.asarray(x_physical, float) - self.low) / (self.high - self.low) - 1.0


_BRIDGES: dict = {}     # process-wide cache of built bridges (keyed as simulate_batch keys them)


def shared_bridges() -> dict:
    """The process-wide bridge cache (pass as ``bridges=`` to simulate_batch):
    building a bridge (modes, tables) costs seconds, a crossing a fraction."""
    return _BRIDGES


def get_bridge(sc: Scenario):
    from ..bridge import build_bridge

    key = bridge_cache_key(sc)
    if key not in _BRIDGES:
        _BRIDGES[key] = build_bridge(sc.bridge, sc.base_dir)
    return _BRIDGES[key]


def fixed_reference(sc: Scenario) -> dict:
    """The fixed reference static extreme per effect for the ``peak``
    objective: ``search.reference_static`` if the scenario has it, else the
    static design envelope (:func:`vbi_env.simulation.static_envelope`) of the
    base scenario, computed once."""
    from ..simulation import assemble, static_envelope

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


def summarize(result: dict, space: SearchSpace, x_physical) -> dict:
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


def evaluate_params(base: Scenario, space: SearchSpace, X, bridges: dict | None = None, executor=None):
    """Simulate the candidates ``X`` (n, d) in ONE :func:`simulate_batch`
    call (or through ``executor``, :mod:`vbi_env.executors`); returns
    ``(summaries, scenarios)``."""
    from ..simulation import simulate_batch

    X = np.atleast_2d(np.asarray(X, float))
    scenarios = [params_to_scenario(base, x, space) for x in X]
    if executor is not None:
        rows = executor.map(scenarios)
    else:
        rows = [r.to_dict() for r in simulate_batch(
            scenarios, record_history=False, bridges=shared_bridges() if bridges is None else bridges)]
    return [summarize(r, space, x) for r, x in zip(rows, X)], scenarios


class ScenarioSearchEnv(gym.Env):
    """Worst-case scenario search as a one-step episode (a contextual-free bandit).

    ## Description
    The agent chooses the free parameters of a crossing (by default the vehicle
    speeds and entry times); the whole crossing is simulated and the reward is
    the search objective (model-spec section 6).  Every episode is one step.

    ## Action Space
    ``Box(-1, 1, (d,), float32)``; component ``i`` maps linearly to the bounds
    of the i-th ``[[search.params]]`` entry (``low + (a + 1) / 2 (high - low)``).

    | Num | Action                         | Min | Max | Unit (after mapping)      |
    |-----|--------------------------------|-----|-----|---------------------------|
    | i   | ``search.params[i].key``       | -1  | 1   | km/h (speed), s (entry)   |

    Without ``[search.params]``: one speed per vehicle in [10 km/h, its maximum],
    then one entry time per vehicle but the first in [0, 3] s.

    ## Observation Space
    ``Box(-1, 1, (1,), float32)``, always ``[0.0]`` (the problem has no state).

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0   | constant 0  | -1  | 1   | -    |

    ## Rewards
    ``reward = objective`` of the simulated crossing: ``daf`` = max DAF over the
    search effects, or ``peak`` = max dynamic extreme / fixed reference static
    extreme (the static design envelope of the base scenario, computed once and
    stored as ``search.reference_static`` of every candidate).
    ``info``: ``objective``, ``daf``, ``peak``, ``daf_per_effect``,
    ``peak_per_effect``, ``params`` (physical units), ``lift_off``.

    ## Starting State
    Nothing random: ``reset`` returns the constant observation.

    ## Episode End
    Always ``terminated=True`` after the single step; never truncated.

    ## Arguments
    | Parameter   | Type              | Default | Description                                   |
    |-------------|-------------------|---------|-----------------------------------------------|
    | scenario    | Scenario or path  | -       | base scenario (with or without ``[search]``)  |
    | overrides   | dict or None      | None    | dotted-key overrides applied to the base      |
    | objective   | "daf"/"peak"/None | None    | overrides ``search.objective``                |
    | evaluator   | callable or None  | None    | ``f(X (n, d) physical) -> list of info dicts``; replaces the simulation (used by the search drivers to record history) |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario, overrides: dict | None = None, objective: str | None = None,
                 evaluator=None, render_mode=None):
        if evaluator is not None and not callable(evaluator):
            raise ValueError(f"evaluator = {evaluator!r}: expected a callable f(X) -> list of info dicts, or None")
        ov = dict(overrides or {})
        if objective is not None:
            ov["search.objective"] = objective
        self.base = prepare_base(scenario, ov)
        self.space = SearchSpace.from_scenario(self.base)
        self.action_space = spaces.Box(-1.0, 1.0, (self.space.dim,), np.float32)
        self.observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._bridges = shared_bridges()
        self._evaluator = evaluator
        self.render_mode = render_mode

    def evaluate(self, X) -> list:
        """Info dicts of the candidates ``X`` (n, d) in physical units."""
        if self._evaluator is not None:
            X = np.atleast_2d(X)
            out = self._evaluator(X)
            if len(out) < len(X):       # the evaluator's budget ended inside this batch
                raise BudgetExhausted()
            return out
        return evaluate_params(self.base, self.space, X, self._bridges)[0]

    def _obs(self):
        return np.zeros(1, np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action):
        x = self.space.to_physical(env_action(action, (self.space.dim,)))
        info = self.evaluate(x[None, :])[0]
        return self._obs(), float(info["objective"]), True, False, info
