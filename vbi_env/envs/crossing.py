"""``vbi_env/Crossing-v0``: closed-loop speed and entry-timing control during one crossing.

A thin gymnasium wrapper over :class:`~vbi_env.envs.closed_loop.CrossingEpisodes`
with one member (the same machinery as the native vector env
:class:`~vbi_env.envs.crossing_vector.CrossingVectorEnv`).
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..validation import env_action, env_options, env_seed, output_path
from .closed_loop import Arguments as _Arguments, CrossingEpisodes, check_arguments  # noqa: F401  (re-exported)


def member_info(info: dict, b: int, effects) -> dict:
    """Member ``b``'s entries of a batched step info, as plain Python values."""
    dafs = info["daf_per_effect"][b]
    scalar = lambda x: None if not np.isfinite(x) else float(x)  # noqa: E731
    return {"objective": float(info["objective"][b]), "daf": scalar(info["daf"][b]), "peak": scalar(info["peak"][b]),
            "daf_per_effect": {e.name: scalar(x) for e, x in zip(effects, dafs)},
            "speed_kmh": info["speed_kmh"][b].tolist(), "acceleration_mps2": info["acceleration_mps2"][b].tolist(),
            "time_s": float(info["time_s"][b]), "vehicles_left": int(info["vehicles_left"][b]),
            "diverged": bool(info["diverged"][b]), "entry_time_s": info["entry_time_s"][b].tolist()}


def record_replay(episodes: CrossingEpisodes, b: int, path: str) -> str:
    """Write the rerun recording of member ``b``'s episode (its open-loop
    replay, :meth:`CrossingEpisodes.episode_scenario`) to ``path``."""
    from ..recording import record
    from ..simulation import simulate

    result = simulate(episodes.episode_scenario(b), bridge=episodes.bridge)
    return str(record(result, path))


class CrossingEnv(gym.Env):
    """Closed-loop control of the vehicle speeds during one bridge crossing.

    ## Description
    The scenario's vehicles start on their approaches (static equilibrium, the
    bridge at rest) exactly as in :func:`vbi_env.simulate`.  Every step the agent
    sets one acceleration per vehicle, held for ``control_interval`` seconds
    while the coupled vehicle-bridge equations are integrated (fixed-step
    RK4, the scenario's ``solver.dt``); on the first step it also sets each
    vehicle's entry delay.  Accelerating and braking load the vehicles'
    pitch (longitudinal inertia: d'Alembert forces at every body's centre of
    gravity, tyre forces at the road, the hinge force at its height).  The goal of the default
    reward is adversarial: drive so that the dynamic response (DAF or peak
    effect) becomes as large as possible - a closed-loop worst-case search.
    The episode machinery is :class:`~vbi_env.envs.closed_loop.CrossingEpisodes`
    (shared with the native vector env :class:`~vbi_env.envs.crossing_vector.CrossingVectorEnv`).

    ## Action Space
    ``Box(-1, 1, (2 n_vehicles,), float32)``.

    | Num      | Action                                           | Min | Max | Unit                          |
    |----------|--------------------------------------------------|-----|-----|-------------------------------|
    | i        | acceleration command of vehicle i                | -1  | 1   | x ``max_accel`` m/s^2         |
    | nv + i   | entry delay of vehicle i (first step only)       | -1  | 1   | x ``max_entry_delay_s`` s     |

    The command ``a_i * max_accel`` is clipped to the adhesion limit
    ``mu g`` and the vehicle type's traction / braking limits (its data
    file), then held as a speed linear in travel over the interval (the
    exact form of a ``speed_profile`` piece, so episodes replay open loop),
    clipped so that the speed at the end of the interval (hence throughout
    it) stays in ``[v_min, v_max_i]``; ``v_max_i`` = min(``v_max_kmh``, the
    vehicle type's maximum).  Vehicles that have left the deck keep their
    speed.  The entry delay shifts the time the front axle reaches its entry
    end by ``d_i max_entry_delay_s`` (negative: earlier) and is read on the
    first step only, while every vehicle is on its approach (the start is
    re-planned as the open-loop crossing with those entry times); later
    steps ignore it.

    ## Observation Space
    ``Box(low, high, (3 nv + 2 N + E + nv + 1,), float32)`` (nv vehicles, N
    bridge modes, E effects); values outside the bounds are clipped.

    | Num                   | Observation                                              | Min          | Max         | Unit |
    |-----------------------|----------------------------------------------------------|--------------|-------------|------|
    | 0 .. nv-1             | front-axle travel past its entry end, vehicle i          | -s_bound     | s_bound     | m    |
    | nv .. 2nv-1           | speed of vehicle i                                        | 0            | max v_max   | m/s  |
    | 2nv .. 2nv+N-1        | modal displacement q_j of the bridge                      | -1e3         | 1e3         | modal |
    | 2nv+N .. 2nv+2N-1     | modal velocity dq_j/dt                                    | -1e3         | 1e3         | modal/s |
    | 2nv+2N .. +E-1        | current effect value / \\|reference static extreme\\|    | -10          | 10          | -    |
    | next nv               | min over the vehicle's wheels of force / static load     | 0            | 10          | -    |
    | next nv               | max over the vehicle's wheels of force / static load     | 0            | 10          | -    |
    | last                  | time since the start of the run                          | 0            | time_limit  | s    |

    ``s_bound = approach_length + bridge length + longest vehicle + travel_margin``.
    Observations are taken one solver step (``solver.dt``) before the end of
    the interval: that step is integrated with the next command, so the
    command's first instant is treated as in an open-loop run (exact replay).
    Once every vehicle is past the deck (speeds never fall below
    ``v_min_kmh``, so none comes back), the rest of the episode integrates the
    bridge's free vibration alone, as an open-loop crossing does: the
    wheel-force ratios then keep their values of that moment, and the actions
    change nothing.
    The effects are the scenario's ``[[effects]]`` (or the defaults: deflection
    and moment at each span midpoint and the moment over each interior support,
    on the lane lines);
    the reference static extreme is ``search.reference_static`` or the static
    design envelope of the scenario (:func:`vbi_env.simulation.static_envelope`).

    ## Rewards
    ``reward_t = J_t - J_{t-1}`` with ``J_0 = 0``, where ``J_t`` is the running
    objective after step t: ``objective = "daf"``: max over the search effects
    of the running DAF (dynamic extreme / static extreme so far, counted once
    the static extreme exceeds 5 % of the reference); ``"peak"``: max of
    running dynamic extreme / fixed reference.  On the terminal step ``J`` is
    the exact final objective (as :func:`vbi_env.simulate` reports it), so the
    **undiscounted episode return equals the final objective**.  With zero
    actions the episode is the open-loop crossing of the scenario.
    ``info``: ``objective`` (J_t), ``daf``, ``peak``, ``daf_per_effect``
    (running), ``speed_kmh``, ``acceleration_mps2`` (applied, after clipping),
    ``time_s``, ``vehicles_left``, ``diverged``, ``entry_time_s``; with
    ``record_path`` the last step's info also has ``recording`` (the ``.rrd``
    written, a replay of :meth:`episode_scenario`).  The episode replays as a
    scenario: :meth:`save_episode` writes it as TOML (speed profiles and entry
    times) and ``vbi run`` gives the same objective (terminated episodes).

    ## Starting State
    As the scenario: every vehicle on its approach with its front axle
    ``approach_length`` before its entry end at its start time; the bridge at
    rest.  ``randomize=True``: the initial speeds are drawn uniformly from
    ``[v_min, v_max_i]`` with the env's ``np_random`` (``reset(seed=...)`` is
    reproducible); otherwise the scenario speeds (clipped to the bounds).

    ## Episode End
    * Termination: ``free_vibration`` seconds after the last axle of the last
      vehicle has left the deck (the same end rule as the open-loop run), or
      the state diverged (``info["diverged"]``, reward 0 on that step).
    * Truncation: ``time_limit_s`` of simulated time (default: the time the
      slowest possible crossing needs, + 2 s).

    ## Arguments
    | Parameter          | Type             | Default | Description                                        |
    |--------------------|------------------|---------|----------------------------------------------------|
    | scenario           | Scenario or path | -       | the crossing                                       |
    | overrides          | dict or None     | None    | dotted-key overrides (as ``--set``)                |
    | control_interval   | float            | 0.1     | s per step (>= solver.dt, rounded to whole solver steps) |
    | max_accel          | float            | 2.0     | m/s^2 for an action of 1                           |
    | max_entry_delay_s  | float            | 1.0     | s for an entry-delay action of +-1 (0: no timing action) |
    | mu                 | float            | 0.8     | tyre-road adhesion: \\|a\\| <= mu g                  |
    | max_jerk           | float or None    | None    | m/s^3: the acceleration moves by <= max_jerk x control_interval per step (None: no limit) |
    | v_min_kmh          | float            | 10.0    | lower speed bound                                  |
    | v_max_kmh          | float or None    | None    | upper bound (None: each vehicle type's maximum)    |
    | objective          | str or None      | None    | "daf" / "peak" (None: the scenario's ``[search]``) |
    | randomize          | bool             | False   | random initial speeds at reset                     |
    | time_limit_s       | float or None    | None    | truncation time (s of simulated time)              |
    | travel_margin_m    | float or None    | None    | road sampled beyond the nominal travel (None: max speed x time limit) |
    | record_path        | str or None      | None    | write a rerun recording of each episode (``{episode}`` in the name numbers them) |

    ## Vector Env and Autoreset
    ``gymnasium.make_vec("vbi_env/Crossing-v0", num_envs=N,
    vectorization_mode="vector_entry_point", scenario=sc)`` builds the native
    batched env :class:`~vbi_env.envs.crossing_vector.CrossingVectorEnv`: all N
    members advance in one compiled call per control interval, and member k
    under an action sequence gives this env's episode under it.  Autoreset mode
    ``SAME_STEP``; ``reset(seed=[s_0, ..., s_{N-1}])`` seeds each member.
    :class:`~vbi_env.envs.crossing_vector.SB3CrossingVecEnv` adapts it to
    stable-baselines3.

    ## Version History
    * v0: initial version, with the entry-delay actions, the longitudinal
      inertia, the adhesion and vehicle-type limits and ``max_jerk``.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario, overrides: dict | None = None, control_interval: float = 0.1,
                 max_accel: float = 2.0, v_min_kmh: float = 10.0, v_max_kmh: float | None = None,
                 objective: str | None = None, randomize: bool = False, time_limit_s: float | None = None,
                 travel_margin_m: float | None = None, record_path=None, render_mode=None,
                 max_entry_delay_s: float = 1.0, mu: float = 0.8, max_jerk: float | None = None):
        record_path = None if record_path is None else output_path("record_path", record_path, episode=0)
        self.episodes = CrossingEpisodes(scenario, 1, overrides, control_interval, max_accel, v_min_kmh, v_max_kmh,
                                         objective, randomize, time_limit_s, travel_margin_m, max_entry_delay_s, mu,
                                         max_jerk)
        ep = self.episodes
        self.scenario, self.objective, self.nv, self.effects = ep.scenario, ep.objective, ep.nv, ep.effects
        self.control_interval, self.time_limit_s = ep.control_interval, ep.time_limit_s
        self.render_mode = render_mode
        self.record_path = record_path
        self.episode = -1
        low, high = ep.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ep.n_actions,), np.float32)
        self._started = False

    def reset(self, *, seed=None, options=None):
        env_options(options)
        super().reset(seed=env_seed(seed))
        obs = self.episodes.reset([0], [self.np_random])[0]
        self.episode += 1
        self._started = True
        ep = self.episodes
        info = {"objective": 0.0, "objective_name": self.objective, "daf": None, "peak": None,
                "daf_per_effect": {e.name: None for e in self.effects},
                "speed_kmh": (ep.initial_speeds_mps[0] * 3.6).tolist(), "acceleration_mps2": [0.0] * self.nv,
                "time_s": float(ep.t[0]), "vehicles_left": 0, "diverged": False,
                "entry_time_s": ep.entry_s[0].tolist()}
        return obs, info

    def step(self, action):
        if not self._started or self.episodes.done[0]:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        a = env_action(action, (self.episodes.n_actions,))
        r = self.episodes.step(np.asarray(a, float)[None, :])
        info = member_info(r.info, 0, self.effects)
        info["objective_name"] = self.objective
        terminated, truncated = bool(r.terminated[0]), bool(r.truncated[0])
        if (terminated or truncated) and self.record_path is not None and not info["diverged"]:
            info["recording"] = record_replay(self.episodes, 0, self.record_path.format(episode=self.episode))
        return r.obs[0], float(r.reward[0]), terminated, truncated, info

    def episode_scenario(self):
        """The episode so far as a scenario (speed profiles and entry times) that replays it open loop."""
        return self.episodes.episode_scenario(0)

    def save_episode(self, path):
        """Write :meth:`episode_scenario` as a scenario TOML (``vbi run`` replays it); returns the path."""
        from ..scenario import dump_scenario

        return dump_scenario(self.episode_scenario(), path)
