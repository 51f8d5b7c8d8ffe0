"""``vbi_env/ScenarioSearch-v0``: one step = one whole crossing.

The search space and the evaluation of candidates are
:mod:`vbi_env.search.space` (the env wraps the search layer, not the
reverse).  Everything here is episode bookkeeping and the action mapping.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..search.space import BudgetExhausted, SearchSpace, evaluate_params, prepare_base, shared_bridges
from ..scenario import check_overrides
from ..validation import env_action, env_options, env_seed

__all__ = ["ScenarioSearchEnv", "SearchSpace"]


class ScenarioSearchEnv(gym.Env):
    """Worst-case scenario search as a one-step bandit: one action = one whole crossing.

    ## Description
    The agent chooses the free parameters of a crossing (by default the vehicle
    speeds and entry times); the whole crossing is simulated and the reward is
    the search objective (``daf`` or ``peak``).  **Every episode is one step**
    and the observation is constant, so this is a (non-contextual) bandit, not
    a sequential control problem: an agent learns a distribution over
    crossings, and its return is the objective of the crossing it proposed.
    Closed-loop control during a crossing is ``vbi_env/Crossing-v0``.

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
    | backend     | "cpu"/"cuda"      | "cpu"   | where the crossings integrate (``simulate_batch``); ``"cuda"`` pays in the vector env from thousands of ``num_envs`` |

    ## Vector Env and Autoreset
    :class:`~vbi_env.envs.vector.ScenarioSearchVectorEnv` (``num_envs=B``)
    evaluates B candidates per ``step`` in one ``simulate_batch`` call, with
    ``SAME_STEP`` autoreset (every member terminates and is reset on every
    step); :class:`~vbi_env.envs.vector.SB3ScenarioSearchVecEnv` adapts it to
    stable-baselines3.  ``vbi search --method ppo|sac`` trains on these.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario, overrides: dict | None = None, objective: str | None = None,
                 evaluator=None, render_mode=None, backend: str = "cpu"):
        from ..solver.fixed_step import check_backend

        if evaluator is not None and not callable(evaluator):
            raise ValueError(f"evaluator = {evaluator!r}: expected a callable f(X) -> list of info dicts, or None")
        self.backend = check_backend(backend, available=True)
        ov = check_overrides(overrides)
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
        return evaluate_params(self.base, self.space, X, self._bridges, backend=self.backend)[0]

    def _obs(self):
        return np.zeros(1, np.float32)

    def reset(self, *, seed=None, options=None):
        env_options(options)
        super().reset(seed=env_seed(seed))
        return self._obs(), {}

    def step(self, action):
        x = self.space.to_physical(env_action(action, (self.space.dim,)))
        info = self.evaluate(x[None, :])[0]
        return self._obs(), float(info["objective"]), True, False, info
