"""Native batched ``vbi_env/Crossing-v0``: ``num_envs`` closed-loop crossings,
ONE compiled :func:`~vbi_env.solver.fixed_step.advance` call per control interval.

``gymnasium.make_vec("vbi_env/Crossing-v0", num_envs=N,
vectorization_mode="vector_entry_point", scenario=...)`` builds
:class:`CrossingVectorEnv`.  Its members are episodes of
:class:`~vbi_env.envs.closed_loop.CrossingEpisodes`, the machinery of the
single env: member k driven by an action sequence gives the single env's
episode under that sequence (same rewards, same objective).

Autoreset mode: ``AutoresetMode.SAME_STEP``.  A member whose episode ends is
reset within that ``step``: the returned observation is its next episode's
first, ``infos["final_obs"]`` / ``infos["final_info"]`` (masked by
``infos["_final_obs"]``) hold the finished episode's.  Seeds: ``reset(seed=s)``
seeds member i with ``s + i``; ``reset(seed=[s_0, ..., s_{N-1}])`` each member
with its own (member i then draws what ``CrossingEnv.reset(seed=s_i)`` draws).

:class:`SB3CrossingVecEnv` adapts it to stable-baselines3's ``VecEnv``.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..extras import require
from ..validation import Where, env_action, env_count, env_errors, env_options, env_seed, integer, output_path
from .closed_loop import CrossingEpisodes
from .crossing import member_info, record_replay


class CrossingVectorEnv(VectorEnv):
    """``num_envs`` members of ``vbi_env/Crossing-v0`` integrated together.

    Keywords as :class:`~vbi_env.envs.crossing.CrossingEnv`, plus ``num_envs``,
    ``record_members`` (member indices whose finished episodes are written
    to rerun; ``record_path`` may contain ``{member}`` and ``{episode}``) and
    ``backend`` (``"cpu"``, or ``"cuda"``: each control interval's steps of
    all members in one GPU launch, one thread per member, the same
    observations and rewards; it launches and copies the state once per
    interval, so it pays only for thousands of members).
    ``infos`` is the gymnasium vector dict (arrays with ``_key`` masks); a
    finished episode's ``final_info`` has ``episode_overrides``: the scenario
    overrides (speed profiles, entry times) that replay it open loop
    (:meth:`episode_scenario`).  ``episodes.episode_scenario(i)`` gives member
    i's running episode.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, scenario, num_envs: int = 8, record_members=(), record_path=None, **kw):
        self.num_envs = env_count("num_envs", num_envs)
        kw.pop("render_mode", None)
        kw.pop("max_episode_steps", None)
        self.record_members = _members("record_members", record_members, self.num_envs)
        if self.record_members and record_path is None:
            raise ValueError("record_members needs record_path")
        self.record_path = (None if record_path is None
                            else output_path("record_path", record_path, member=0, episode=0))
        self.episodes = CrossingEpisodes(scenario, self.num_envs, **kw)
        ep = self.episodes
        low, high = ep.observation_bounds()
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (ep.n_actions,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False
        self.episode_count = np.zeros(self.num_envs, np.int64)
        self.rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self.last_step_info: dict = {}

    def episode_scenario(self, episode_overrides: dict):
        """The scenario that replays a finished episode (its ``final_info["episode_overrides"]``)."""
        from ..scenario import with_overrides

        return with_overrides(self.episodes.scenario, episode_overrides)

    def _seed(self, seed):
        seed = env_seed(seed, self.num_envs)
        if seed is None:
            return
        seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
        self.rngs = [seeding.np_random(int(s))[0] for s in seeds]
        self._np_random, self._np_random_seed = seeding.np_random(int(seeds[0]))
        self.action_space.seed(int(seeds[0]))

    def reset(self, *, seed=None, options=None):
        env_options(options)
        self._seed(seed)
        obs = self.episodes.reset(np.arange(self.num_envs), self.rngs)
        self.episode_count[:] = 0
        self._started = True
        return obs, {}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = env_action(actions, (self.num_envs, self.episodes.n_actions))
        r = self.episodes.step(np.asarray(actions, float))
        ended = r.terminated | r.truncated
        effects = self.episodes.effects
        infos = {key: value for key, value in r.info.items()}
        infos.update({"_" + key: np.ones(self.num_envs, bool) for key in r.info})
        self.last_step_info = r.info
        obs = r.obs
        if ended.any():
            final_obs = np.empty(self.num_envs, dtype=object)
            final_info = np.empty(self.num_envs, dtype=object)
            for b in np.flatnonzero(ended):
                info = member_info(r.info, b, effects)
                if b in self.record_members and not r.info["diverged"][b]:
                    path = self.record_path.format(member=b, episode=int(self.episode_count[b]))
                    info["recording"] = record_replay(self.episodes, int(b), path)
                info["episode_overrides"] = self.episodes.episode_overrides(int(b))
                final_obs[b] = obs[b].copy()
                final_info[b] = info
            idx = np.flatnonzero(ended)
            obs = obs.copy()
            obs[idx] = self.episodes.reset(idx, [self.rngs[b] for b in idx])
            self.episode_count[idx] += 1
            infos.update(final_obs=final_obs, _final_obs=ended.copy(), final_info=final_info,
                         _final_info=ended.copy())
        return obs, r.reward.astype(np.float64), r.terminated, r.truncated, infos


def _members(name: str, value, n: int) -> tuple:
    """Member indices: a list of distinct ints in [0, n); ValueError naming the argument."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        value = (value,)
    if not isinstance(value, (list, tuple, range, np.ndarray)):
        raise ValueError(f"{name} = {value!r}: expected a list of member indices in [0, {n - 1}]")
    with env_errors():
        return tuple(dict.fromkeys(integer(Where(name).at(i), m, ge=0, lt=n) for i, m in enumerate(value)))


def _sb3_base():
    return require("rl", "stable_baselines3.common.vec_env", "the stable-baselines3 adapters").VecEnv


class SB3CrossingVecEnv(_sb3_base()):
    """stable-baselines3 ``VecEnv`` over :class:`CrossingVectorEnv`: ``step_wait``
    advances all ``num_envs`` members in one call; finished members are reset
    in the same step (``infos[i]["terminal_observation"]``,
    ``infos[i]["TimeLimit.truncated"]``, ``infos[i]["episode"]`` with the
    return ``r`` and length ``l`` for SB3's loggers)."""

    def __init__(self, scenario=None, num_envs: int = 8, vector_env: CrossingVectorEnv | None = None, **kw):
        self.venv = vector_env or CrossingVectorEnv(scenario, num_envs=num_envs, **kw)
        super().__init__(self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, np.int64)

    def reset(self):
        seeds = [s for s in self._seeds]
        seed = seeds if all(s is not None for s in seeds) else None
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, term, trunc, infos = self.venv.step(self._actions)
        self._returns += rewards
        self._lengths += 1
        dones = term | trunc
        out = []
        for i in range(self.num_envs):
            d = infos["final_info"][i] if dones[i] else member_info(infos, i, self.venv.episodes.effects)
            d = dict(d)
            if dones[i]:
                d["terminal_observation"] = infos["final_obs"][i]
                d["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                d["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i])}
                self._returns[i] = 0.0
                self._lengths[i] = 0
            out.append(d)
        return obs, rewards.astype(np.float32), dones, out

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
