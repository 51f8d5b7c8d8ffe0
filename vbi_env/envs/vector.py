"""Batched scenario search: B candidate crossings per step, ONE simulate_batch call.

:class:`ScenarioSearchVectorEnv` is a native ``gymnasium.vector.VectorEnv``
(not N copies of the single env in a Python loop): ``step(actions)`` maps the
(B, d) actions to B scenarios and integrates them together.

Autoreset mode: ``AutoresetMode.SAME_STEP``.  Every sub-environment terminates
on every step (one step = one whole crossing = one episode), and is reset in
that same step: the returned observation is already the (constant) first
observation of the next episode, ``info["final_obs"]`` / ``info["final_info"]``
hold the finished episode's.  So each ``step`` call is B fresh episodes; no
step is wasted on a reset (as ``NEXT_STEP`` would).

:class:`SB3ScenarioSearchVecEnv` adapts it to stable-baselines3's ``VecEnv``
interface (``dones`` always True, ``infos[i]["terminal_observation"]``).
"""
from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..extras import require
from ..validation import env_action, env_count, env_options, env_seed
from .search import ScenarioSearchEnv


class ScenarioSearchVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~vbi_env.envs.search.ScenarioSearchEnv`
    simulated in one batch.  Keywords as the single env, plus ``num_envs``.

    ``infos`` is the gymnasium vector dict: each key of the single env's info
    maps to an array (object array for dicts) with a ``_key`` boolean mask.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, scenario=None, num_envs: int = 8, overrides: dict | None = None, objective: str | None = None,
                 evaluator=None, env: ScenarioSearchEnv | None = None, backend: str = "cpu"):
        """``env`` reuses an existing single env (its prepared base scenario,
        evaluator and backend) instead of building one from ``scenario``."""
        self.num_envs = env_count("num_envs", num_envs)
        self.env = env or ScenarioSearchEnv(scenario, overrides=overrides, objective=objective, evaluator=evaluator,
                                            backend=backend)
        self.single_action_space = self.env.action_space
        self.single_observation_space = self.env.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.space = self.env.space
        self.base = self.env.base

    def _obs(self):
        return np.zeros((self.num_envs,) + self.single_observation_space.shape, np.float32)

    def reset(self, *, seed=None, options=None):
        env_options(options)
        seed = env_seed(seed, self.num_envs)
        if seed is not None:
            s = seed if isinstance(seed, int) else seed[0]
            self._np_random, self._np_random_seed = seeding.np_random(s)
            self.action_space.seed(s)
        return self._obs(), {}

    def step(self, actions):
        actions = env_action(actions, (self.num_envs, self.space.dim))
        X = np.stack([self.space.to_physical(a) for a in actions])
        infos_list = self.env.evaluate(X)
        rewards = np.array([i["objective"] for i in infos_list], float)
        term = np.ones(self.num_envs, bool)
        trunc = np.zeros(self.num_envs, bool)
        obs = self._obs()
        infos = {}
        for key in infos_list[0]:
            vals = [i[key] for i in infos_list]
            arr = np.empty(self.num_envs, dtype=object)
            arr[:] = vals
            if all(isinstance(v, (int, float, bool)) and v is not None for v in vals):
                arr = np.array(vals)
            infos[key] = arr
            infos["_" + key] = np.ones(self.num_envs, bool)
        final_info = np.empty(self.num_envs, dtype=object)
        final_info[:] = infos_list
        infos["final_obs"] = obs.copy()
        infos["_final_obs"] = np.ones(self.num_envs, bool)
        infos["final_info"] = final_info
        infos["_final_info"] = np.ones(self.num_envs, bool)
        self.last_infos = infos_list
        return obs, rewards, term, trunc, infos


def _sb3_base():
    return require("rl", "stable_baselines3.common.vec_env", "the stable-baselines3 adapters").VecEnv


class SB3ScenarioSearchVecEnv(_sb3_base()):
    """stable-baselines3 ``VecEnv`` over :class:`ScenarioSearchVectorEnv`:
    ``step_wait`` simulates all ``num_envs`` pending actions in one batch."""

    def __init__(self, scenario=None, num_envs: int = 8, vector_env: ScenarioSearchVectorEnv | None = None, **kw):
        self.venv = vector_env or ScenarioSearchVectorEnv(scenario, num_envs=num_envs, **kw)
        super().__init__(self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions = None

    def reset(self):
        seed = self._seeds[0] if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, term, trunc, _ = self.venv.step(self._actions)
        infos = []
        for i, info in enumerate(self.venv.last_infos):
            d = dict(info)
            d["terminal_observation"] = obs[i].copy()
            d["TimeLimit.truncated"] = False
            infos.append(d)
        return obs, rewards.astype(np.float32), np.ones(self.num_envs, bool), infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv.env, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv.env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.venv.env, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
