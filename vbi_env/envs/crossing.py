"""``vbi_env/Crossing-v0``: closed-loop speed control during one crossing.

The environment owns the episode (the batched coupled system with B = 1, its
state and running extremes) and the action mapping; stepping is
:func:`vbi_env.solver.fixed_step.advance`, speed changes are
:func:`vbi_env.coupling.system.set_acceleration`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..effects.daf import daf as daf_of, nanmax_or_none, peak_ratio, signed_extremes
from ..scenario import Scenario, load_scenario, with_overrides
from ..validation import env_action, env_number

EFFECT_BOUND = 10.0         # |effect / reference| bound of the observation
FORCE_RATIO_BOUND = 10.0    # wheel force / static wheel load bound
STATE_BOUND = 1e3           # the integrator's divergence limit on |state|
DAF_GUARD = 0.05            # running DAF counted once |static extreme| >= 5 % of |reference|


class _Arguments(NamedTuple):
    """The checked numeric constructor arguments of :class:`CrossingEnv` (SI units)."""

    control_interval_s: float
    max_accel_mps2: float
    v_min_mps: float
    v_max_mps: float | None
    time_limit_s: float | None
    travel_margin_m: float | None


def check_arguments(dt_s: float, control_interval, max_accel, v_min_kmh, v_max_kmh, time_limit_s,
                    travel_margin_m) -> _Arguments:
    """ValueError naming the first argument out of range (``v_min_kmh = 0: expected a number > 0``)."""
    v_min = env_number("v_min_kmh", v_min_kmh, gt=0.0)
    v_max = env_number("v_max_kmh", v_max_kmh, optional=True, gt=v_min)
    return _Arguments(env_number("control_interval", control_interval, ge=dt_s),
                      env_number("max_accel", max_accel, gt=0.0), v_min / 3.6, None if v_max is None else v_max / 3.6,
                      env_number("time_limit_s", time_limit_s, optional=True, gt=0.0),
                      env_number("travel_margin_m", travel_margin_m, optional=True, ge=0.0))


class CrossingEnv(gym.Env):
    """Closed-loop control of the vehicle speeds during one bridge crossing.

    ## Description
    The scenario's vehicles start on their approaches (static equilibrium, the
    bridge at rest) exactly as in :func:`vbi_env.simulate`.  Every step the agent
    sets one acceleration per vehicle, held constant for ``control_interval``
    seconds while the coupled vehicle-bridge equations are integrated
    (fixed-step RK4, the scenario's ``solver.dt``).  The goal of the default
    reward is adversarial: drive so that the dynamic response (DAF or peak
    effect) becomes as large as possible - a closed-loop worst-case search.
    Entry delays have no separate action: decelerating on the approach delays
    a vehicle's entry (speeds stay >= ``v_min_kmh``).

    ## Action Space
    ``Box(-1, 1, (n_vehicles,), float32)``.

    | Num | Action                                      | Min | Max | Unit                         |
    |-----|---------------------------------------------|-----|-----|------------------------------|
    | i   | acceleration command of vehicle i           | -1  | 1   | x ``max_accel`` m/s^2        |

    The command ``a_i * max_accel`` is clipped so that the speed at the end of
    the interval (hence throughout it) stays in ``[v_min, v_max_i]``;
    ``v_max_i`` = min(``v_max_kmh``, the vehicle type's maximum).  Vehicles
    that have left the deck keep their speed.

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
    The effects are the scenario's ``[[effects]]`` (or the model-spec defaults);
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
    ``time_s``, ``vehicles_left``, ``diverged``; with ``record_path`` the last
    step's info also has ``recording`` (the ``.rrd`` written).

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
    | v_min_kmh          | float            | 10.0    | lower speed bound                                  |
    | v_max_kmh          | float or None    | None    | upper bound (None: each vehicle type's maximum)    |
    | objective          | str or None      | None    | "daf" / "peak" (None: the scenario's ``[search]``) |
    | randomize          | bool             | False   | random initial speeds at reset                     |
    | time_limit_s       | float or None    | None    | truncation time (s of simulated time)              |
    | travel_margin_m    | float or None    | None    | road sampled beyond the nominal travel (None: max speed x time limit) |
    | record_path        | str or None      | None    | write a rerun recording of each episode (``{episode}`` in the name numbers them) |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario, overrides: dict | None = None, control_interval: float = 0.1,
                 max_accel: float = 2.0, v_min_kmh: float = 10.0, v_max_kmh: float | None = None,
                 objective: str | None = None, randomize: bool = False, time_limit_s: float | None = None,
                 travel_margin_m: float | None = None, record_path=None, render_mode=None):
        from ..road import build_road
        from ..search.space import get_bridge
        from ..simulation import assemble, scenario_effects, static_envelope, vehicle_models

        ov = dict(overrides or {})
        if objective is not None:
            ov["search.objective"] = objective
        if isinstance(scenario, Scenario):
            sc = with_overrides(scenario, ov) if ov else scenario
        else:
            sc = load_scenario(scenario, ov)
        args = check_arguments(sc.dt_s, control_interval, max_accel, v_min_kmh, v_max_kmh, time_limit_s,
                               travel_margin_m)
        self.scenario = sc
        self.objective = sc.search.objective
        self.render_mode = render_mode
        self.bridge = get_bridge(sc)
        self.vehicles = vehicle_models(sc)
        self.road = build_road(sc.road, sc.base_dir)
        self.effects = scenario_effects(sc, self.bridge)
        self.nv = len(self.vehicles)
        self.dt_s = sc.dt_s
        self.steps_per_action = max(1, int(round(args.control_interval_s / sc.dt_s)))
        self.control_interval = self.steps_per_action * sc.dt_s
        self.max_accel = args.max_accel_mps2
        self.v_min = args.v_min_mps
        vmax_types = np.array([m.max_speed_mps for m in self.vehicles], float)
        self.v_max = vmax_types if args.v_max_mps is None else np.minimum(vmax_types, args.v_max_mps)
        self.v_max = np.maximum(self.v_max, self.v_min + 1e-3)
        self.randomize = bool(randomize)
        self.length_m = self.bridge.length_m
        self.vehicle_length = np.array([m.length_m for m in self.vehicles], float)

        nominal = assemble([sc], bridge=self.bridge, vehicles=self.vehicles)
        names = [e.name for e in self.effects]
        ref = static_envelope(nominal, 0)
        if sc.search.reference_static:
            ref = np.array([float(sc.search.reference_static.get(n, r)) for n, r in zip(names, ref)])
        self.reference = ref
        self.chosen = np.array([not sc.search.effects or n in sc.search.effects for n in names])
        self.layout = nominal.layout
        self.E = len(self.effects)
        self.wheel_slices = nominal.wheel_slices
        self.static_load = nominal.tables.vehicle.static_load

        # the slowest crossing: every vehicle at v_min from its furthest possible start
        entries = np.array([v.entry_time_s for v in sc.vehicles], float)
        spread = float(entries.max() - entries.min())
        s_back = sc.approach_length_m + float(self.v_max.max()) * spread
        slowest = (s_back + self.length_m + float(self.vehicle_length.max())) / self.v_min
        self.time_limit_s = args.time_limit_s if args.time_limit_s is not None else slowest + sc.free_vibration_s + 2.0
        self.record_path = None if record_path is None else str(record_path)
        self.episode = -1
        self.travel_margin_m = (args.travel_margin_m if args.travel_margin_m is not None
                                else float(self.v_max.max()) * self.time_limit_s + 10.0)
        s_bound = s_back + self.length_m + float(self.vehicle_length.max()) + self.travel_margin_m

        nv, N, E = self.nv, self.layout.n_modes, self.E
        low = np.concatenate([np.full(nv, -s_bound), np.zeros(nv), np.full(2 * N, -STATE_BOUND),
                              np.full(E, -EFFECT_BOUND), np.zeros(2 * nv), [0.0]])
        high = np.concatenate([np.full(nv, s_bound), np.full(nv, float(self.v_max.max())),
                               np.full(2 * N, STATE_BOUND), np.full(E, EFFECT_BOUND),
                               np.full(2 * nv, FORCE_RATIO_BOUND), [self.time_limit_s]])
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (nv,), np.float32)
        self.system = None

    # ------------------------------------------------------------ helpers
    def _build(self, speeds_mps):
        from ..simulation import assemble

        sc = with_overrides(self.scenario, {f"vehicles.{i}.speed_mps": float(s) for i, s in enumerate(speeds_mps)})
        self.episode_scenario = sc
        return assemble([sc], bridge=self.bridge, vehicles=self.vehicles, travel_margin_m=self.travel_margin_m)

    def _running(self, final: bool):
        m = self.monitor
        st, dyn = signed_extremes(m.dyn_max[0], m.dyn_min[0], m.st_max[0], m.st_min[0])
        dyn = np.where(np.isfinite(dyn), dyn, 0.0)
        st = np.where(np.isfinite(st), st, 0.0)
        dafs = daf_of(st, dyn)
        if not final:
            dafs = np.where(np.abs(st) >= DAF_GUARD * np.abs(self.reference), dafs, np.nan)
        peaks = peak_ratio(np.where(np.isfinite(m.dyn_max[0]), m.dyn_max[0], 0.0),
                           np.where(np.isfinite(m.dyn_min[0]), m.dyn_min[0], 0.0), self.reference)
        d = nanmax_or_none(dafs[self.chosen])
        p = nanmax_or_none(peaks[self.chosen])
        return dafs, d, p

    def _obs(self):
        from ..coupling.system import travel_at

        s, v = travel_at(self.system.kin, self.t)
        y = self.y[0]
        lay = self.layout
        F = self.monitor.last_force[0]
        ratio = F / np.where(self.static_load > 0, self.static_load, 1.0)
        fmin = [ratio[sl].min() if sl.stop > sl.start else 1.0 for sl in self.wheel_slices]
        fmax = [ratio[sl].max() if sl.stop > sl.start else 1.0 for sl in self.wheel_slices]
        eff = self.monitor.last_dyn[0, :self.E] / np.where(np.abs(self.reference) > 0, np.abs(self.reference), 1.0)
        obs = np.concatenate([s[0], v[0], y[lay.bridge_q], y[lay.bridge_v], eff, fmin, fmax, [self.t[0] - self.t0]])
        obs = np.nan_to_num(obs, nan=0.0)
        return np.clip(obs, self.observation_space.low, self.observation_space.high).astype(np.float32)

    # --------------------------------------------------------------- API
    def reset(self, *, seed=None, options=None):
        from ..solver.fixed_step import Monitor

        super().reset(seed=seed)
        if self.randomize:
            speeds = self.np_random.uniform(self.v_min, self.v_max)
        else:
            speeds = np.clip([v.speed_mps for v in self.scenario.vehicles], self.v_min, self.v_max)
        self.initial_speeds_mps = np.asarray(speeds, float)
        self.system = self._build(self.initial_speeds_mps)
        self.y = self.system.initial_state()
        self.t = self.system.t0_s.copy()
        self.t0 = float(self.t[0])
        self.steps_left = np.array([np.iinfo(np.int64).max // 4], np.int64)
        self.steps_done = 0
        self.final_steps = None            # total steps once every vehicle has left
        self.leave_time = np.full(self.nv, np.nan)
        self.monitor = Monitor.empty(1, self.E, self.system.n_wheels)
        self.episode += 1
        self.history = None
        if self.record_path is not None:
            from ..solver.fixed_step import History

            capacity = int(math.ceil(self.time_limit_s / self.dt_s)) + 2
            self.history = History.empty(1, capacity, self.system.n_state, self.system.n_wheels, self.E)
        self.prev_objective = 0.0
        self.done = False
        return self._obs(), self._info(np.zeros(self.nv), 0.0, None, None, np.full(self.E, np.nan), False)

    def _info(self, acc, objective, d, p, dafs, diverged):
        from ..coupling.system import travel_at

        _, v = travel_at(self.system.kin, self.t)
        return {"objective": float(objective), "objective_name": self.objective, "daf": d, "peak": p,
                "daf_per_effect": {e.name: (None if not np.isfinite(x) else float(x)) for e, x in zip(self.effects, dafs)},
                "speed_kmh": (v[0] * 3.6).tolist(), "acceleration_mps2": np.asarray(acc, float).tolist(),
                "time_s": float(self.t[0]), "vehicles_left": int(np.isfinite(self.leave_time).sum()),
                "diverged": bool(diverged)}

    def _update_leaving(self):
        from ..coupling.system import travel_at

        kin = self.system.kin
        s, _ = travel_at(kin, self.t)
        for i in range(self.nv):
            s_leave = self.length_m + self.vehicle_length[i]
            if np.isnan(self.leave_time[i]) and s[0, i] >= s_leave:
                s0, v0, a = kin.seg_s[0, i, 0], kin.seg_v[0, i, 0], kin.seg_a[0, i, 0]
                if abs(a) < 1e-12:
                    tau = (s_leave - s0) / v0
                else:
                    tau = (-v0 + math.sqrt(max(v0 * v0 + 2.0 * a * (s_leave - s0), 0.0))) / a
                self.leave_time[i] = kin.seg_t[0, i, 0] + tau
        if self.final_steps is None and np.all(np.isfinite(self.leave_time)):
            t_end = float(self.leave_time.max()) + self.scenario.free_vibration_s
            self.final_steps = max(int(math.ceil((t_end - self.t0) / self.dt_s - 1e-9)), self.steps_done)

    def step(self, action):
        from ..coupling.system import set_acceleration, travel_at
        from ..solver.fixed_step import advance

        if self.system is None or self.done:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        a = np.clip(env_action(action, (self.nv,)), -1.0, 1.0) * self.max_accel
        _, v = travel_at(self.system.kin, self.t)
        T = self.control_interval
        acc = np.clip(a, (self.v_min - v[0]) / T, (self.v_max - v[0]) / T)
        acc = np.where(np.isfinite(self.leave_time), 0.0, acc)
        set_acceleration(self.system.kin, self.t, acc[None, :])
        n = self.steps_per_action
        if self.final_steps is not None:
            n = min(n, self.final_steps - self.steps_done)
        last = self.final_steps is not None and self.steps_done + n >= self.final_steps
        before = int(self.steps_left[0])
        advance(self.system, self.y, self.t, n, self.steps_left, self.monitor, self.history, observe_end=last)
        self.steps_done += before - int(self.steps_left[0])
        diverged = bool(np.isfinite(self.monitor.diverged_at[0]))
        if not last and not diverged:
            self._update_leaving()
            if self.final_steps is not None and self.steps_done >= self.final_steps:
                advance(self.system, self.y, self.t, 0, self.steps_left, self.monitor, self.history, observe_end=True)
                last = True
        terminated = bool(last or diverged)
        if diverged:
            dafs, d, p = np.full(self.E, np.nan), None, None
            objective, reward = self.prev_objective, 0.0
        else:
            dafs, d, p = self._running(final=terminated)
            objective = (d if self.objective == "daf" else p) or 0.0
            reward = objective - self.prev_objective
        self.prev_objective = objective
        truncated = bool(not terminated and self.t[0] - self.t0 >= self.time_limit_s - 1e-9)
        self.done = terminated or truncated
        info = self._info(acc, objective, d, p, dafs, diverged)
        if self.done and self.record_path is not None and not diverged:
            info["recording"] = self.record_episode()
        return self._obs(), float(reward), terminated, truncated, info

    def record_episode(self) -> str:
        """Write the rerun recording of the episode so far (closed-loop speeds
        as driven) to ``record_path``; returns the path."""
        from ..recording import record
        from ..simulation import collect_results

        n = int(self.history.count[0])
        self.system.n_steps[0] = max(n - 1, 0)
        result = collect_results([self.episode_scenario], self.system, self.monitor, 0.0, self.history)[0]
        return str(record(result, self.record_path.format(episode=self.episode)))
