"""The closed-loop episode machinery shared by ``vbi_env/Crossing-v0`` (one
member) and its native vector env (B members).

:class:`CrossingEpisodes` owns B closed-loop crossings of one scenario in ONE
:class:`~vbi_env.coupling.system.CoupledSystem`: every control interval is
one :func:`~vbi_env.solver.fixed_step.advance` call for all members.  A
member's result does not depend on the others in its batch, so member k
driven by an action sequence is the single env's episode.

Control law (the action table is in :class:`~vbi_env.envs.crossing.CrossingEnv`):

* Speed command ``c_i`` in [-1, 1] per vehicle: the acceleration
  ``c_i max_accel`` clipped to the adhesion limit ``mu g`` and the type's
  traction / braking limits, then held over the interval as a speed LINEAR
  IN TRAVEL (``dv/ds = g = a / (v0 + max(a, 0) T)``, the exact exp law of the
  travel segments), clipped so the speed at the end of the interval (hence
  throughout it) stays in ``[v_min, v_max_i]``.  ``|a| <= g v`` never exceeds
  the commanded magnitude.  With ``max_jerk`` (m/s^3) the commanded
  acceleration moves by at most ``max_jerk T`` from the previous interval's
  acceleration at its start (``g v0``; 0 before the first command): a brake
  or throttle that builds up.
  A piecewise-linear speed in travel is exactly a
  ``speed_profile``: the episode replays as a scenario (:meth:`episode_raw`).
* Timing: commands start on solver steps.  The last solver step of every
  interval waits for the next command (its last RK4 stage, at the command
  time, sees the new piece, exactly as one open-loop run of the driven
  profile does), so an observation is the state one solver step before the
  interval's end; the episode's final state is complete.
* Entry delay ``d_i`` in [-1, 1] per vehicle, used on the first step of an
  episode only (every vehicle is then on its approach): the entry time
  shifts by ``d_i max_entry_delay_s`` (negative: earlier), and the member's
  start is re-planned as the open-loop crossing with those entry times.
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from ..effects.daf import daf as daf_of, peak_ratio, signed_extremes
from ..scenario import (MAX_ENTRY_TIME_S, MAX_SPEED_KMH, MIN_SPEED_KMH, Scenario, check_overrides, effect_side,
                        load_scenario, with_overrides)
from ..validation import env_count, env_flag, env_number
from ..vehicles.static_loads import G_MPS2

EFFECT_BOUND = 10.0         # |effect / reference| bound of the observation
FORCE_RATIO_BOUND = 10.0    # wheel force / static wheel load bound
STATE_BOUND = 1e3           # the integrator's divergence limit on |state|
DAF_GUARD = 0.05            # running DAF counted once |static extreme| >= 5 % of |reference|
SEGMENT_FIELDS = ("seg_t", "seg_s", "seg_v", "seg_a", "seg_g")
# Upper bounds that keep an episode's tables finite (a typo like 1e9 would allocate petabytes):
MAX_TIME_LIMIT_S = 36_000.0       # s of simulated time per episode
MAX_TRAVEL_MARGIN_M = 100_000.0   # m of road sampled beyond the nominal travel
MAX_EPISODE_STEPS = 1_000_000     # control intervals per episode (time limit / control interval)
MAX_ROAD_TABLE_BYTES = 8e9        # road heights and slopes of the members' shared row (2 tracks, float64, every 5 mm)
ROAD_TABLE_BYTES_PER_M = 2 * 2 * 8 / 0.005


class Arguments(NamedTuple):
    """The checked numeric constructor arguments (SI units)."""

    control_interval_s: float
    max_accel_mps2: float
    v_min_mps: float
    v_max_mps: float | None
    time_limit_s: float | None
    travel_margin_m: float | None
    max_entry_delay_s: float
    mu: float
    max_jerk_mps3: float | None


def check_arguments(dt_s: float, control_interval, max_accel, v_min_kmh, v_max_kmh, time_limit_s,
                    travel_margin_m, max_entry_delay_s=1.0, mu=0.8, max_jerk=None) -> Arguments:
    """ValueError naming the first argument out of range (``v_min_kmh = 0: expected a number > 0``)."""
    v_min = env_number("v_min_kmh", v_min_kmh, gt=0.0)
    env_number("v_min_kmh", v_min, ge=MIN_SPEED_KMH, le=MAX_SPEED_KMH)     # the scenario's speed range
    v_max = env_number("v_max_kmh", v_max_kmh, optional=True, gt=v_min)
    env_number("v_max_kmh", v_max, optional=True, le=MAX_SPEED_KMH)
    time_limit = env_number("time_limit_s", time_limit_s, optional=True, gt=0.0)
    env_number("time_limit_s", time_limit, optional=True, le=MAX_TIME_LIMIT_S)
    interval = env_number("control_interval", control_interval, ge=dt_s)
    if time_limit is not None:
        env_number("control_interval", interval, ge=dt_s, le=max(time_limit, dt_s))
    return Arguments(interval,
                     env_number("max_accel", max_accel, gt=0.0), v_min / 3.6, None if v_max is None else v_max / 3.6,
                     time_limit,
                     env_number("travel_margin_m", travel_margin_m, optional=True, ge=0.0, le=MAX_TRAVEL_MARGIN_M),
                     env_number("max_entry_delay_s", max_entry_delay_s, ge=0.0, le=MAX_ENTRY_TIME_S),
                     env_number("mu", mu, gt=0.0, le=2.0),
                     env_number("max_jerk", max_jerk, optional=True, gt=0.0))


def check_episode_size(control_interval_s: float, time_limit_s: float, road_m: float, causes: str) -> None:
    """ValueError when the derived episode is too large to allocate: more than
    :data:`MAX_EPISODE_STEPS` control intervals, or road tables beyond
    :data:`MAX_ROAD_TABLE_BYTES` (one road row of ``road_m``: the members share
    it, so their number does not count); ``causes`` names the arguments and
    values that set them."""
    steps = time_limit_s / control_interval_s
    if steps > MAX_EPISODE_STEPS:
        raise ValueError(f"control_interval = {control_interval_s:g}, {causes}: an episode of {time_limit_s:g} s "
                         f"would take {steps:.3g} steps, expected at most {MAX_EPISODE_STEPS}")
    need = road_m * ROAD_TABLE_BYTES_PER_M
    if need > MAX_ROAD_TABLE_BYTES:
        raise ValueError(f"{causes}: the closed-loop road of {road_m:.4g} m needs {need / 1e9:.3g} GB of tables, "
                         f"expected at most {MAX_ROAD_TABLE_BYTES / 1e9:g} GB")


class StepResult(NamedTuple):
    """One control interval of every member: arrays with a leading batch axis."""

    obs: np.ndarray             # (B, n_obs) float32
    reward: np.ndarray          # (B,)
    terminated: np.ndarray      # (B,) bool
    truncated: np.ndarray       # (B,) bool
    info: dict                  # key -> (B, ...) array


def travel_slope(acc_mps2, v0_mps, interval_s, v_min_mps, v_max_mps):
    """``dv/ds`` (1/s) realising an acceleration command over one interval:
    ``g = a / (v0 + max(a, 0) T)`` (so ``g v <= |a|`` throughout), clipped so
    that ``v0 e^{g T}`` stays in ``[v_min, v_max]``."""
    g = acc_mps2 / (v0_mps + np.maximum(acc_mps2, 0.0) * interval_s)
    lo = np.log(v_min_mps / v0_mps) / interval_s
    hi = np.log(v_max_mps / v0_mps) / interval_s
    return np.clip(g, np.minimum(lo, 0.0), np.maximum(hi, 0.0))


def time_to_travel(ds_m, v0_mps, g_per_s):
    """Time (s) to cover ``ds_m`` from speed ``v0`` with ``dv/ds = g``."""
    safe = np.where(g_per_s == 0.0, 1.0, g_per_s)
    return np.where(g_per_s == 0.0, ds_m / v0_mps, np.log1p(g_per_s * ds_m / v0_mps) / safe)


class CrossingEpisodes:
    """``batch`` closed-loop crossings of one scenario (see the module docstring).

    Keywords as :class:`~vbi_env.envs.crossing.CrossingEnv`.  State per member:
    ``y`` (B, n_state), ``t`` (B,), the running :class:`~vbi_env.solver.fixed_step.Monitor`
    rows, the steps done, the vehicles' leave times and the knots of the
    driven speed profile.
    """

    def __init__(self, scenario, batch: int = 1, overrides: dict | None = None, control_interval: float = 0.1,
                 max_accel: float = 2.0, v_min_kmh: float = 10.0, v_max_kmh: float | None = None,
                 objective: str | None = None, randomize: bool = False, time_limit_s: float | None = None,
                 travel_margin_m: float | None = None, max_entry_delay_s: float = 1.0, mu: float = 0.8,
                 max_jerk: float | None = None):
        from ..road import build_road
        from ..search.space import get_bridge
        from ..simulation import assemble, scenario_effects, static_envelope, vehicle_models

        ov = check_overrides(overrides)
        if objective is not None:
            ov["search.objective"] = objective
        if isinstance(scenario, Scenario):
            sc = with_overrides(scenario, ov) if ov else scenario
        else:
            sc = load_scenario(scenario, ov)
        args = check_arguments(sc.dt_s, control_interval, max_accel, v_min_kmh, v_max_kmh, time_limit_s,
                               travel_margin_m, max_entry_delay_s, mu, max_jerk)
        self.B = env_count("num_envs", batch)
        randomize = env_flag("randomize", randomize)
        self.scenario = sc
        self.objective = sc.search.objective
        self.bridge = get_bridge(sc)
        self.vehicles = vehicle_models(sc)
        self.road = build_road(sc.road, sc.base_dir)
        self.effects = scenario_effects(sc, self.bridge)
        self.nv = len(self.vehicles)
        self.dt_s = sc.dt_s
        self.steps_per_action = max(1, int(round(args.control_interval_s / sc.dt_s)))
        self.control_interval = self.steps_per_action * sc.dt_s
        self.max_accel = args.max_accel_mps2
        self.max_entry_delay_s = args.max_entry_delay_s
        self.mu = args.mu
        self.max_jerk = args.max_jerk_mps3
        self.v_min = args.v_min_mps
        vmax_types = np.array([m.max_speed_mps for m in self.vehicles], float)
        self.v_max = vmax_types if args.v_max_mps is None else np.minimum(vmax_types, args.v_max_mps)
        self.v_max = np.maximum(self.v_max, self.v_min + 1e-3)
        adhesion = self.mu * G_MPS2
        self.acc_high = np.array([min(adhesion, m.max_traction_mps2) for m in self.vehicles])
        self.acc_low = -np.array([min(adhesion, m.max_braking_mps2) for m in self.vehicles])
        self.randomize = bool(randomize)
        self.length_m = self.bridge.length_m
        self.vehicle_length = np.array([m.length_m for m in self.vehicles], float)

        from ..simulation import entry_times_s

        self.nominal_entry = np.array(entry_times_s(sc.vehicles, list(self.vehicle_length)), float)
        spread = float(self.nominal_entry.max() - self.nominal_entry.min()) + 2.0 * self.max_entry_delay_s
        s_back = sc.approach_length_m + float(self.v_max.max()) * spread
        slowest = (s_back + self.length_m + float(self.vehicle_length.max())) / self.v_min
        self.time_limit_s = args.time_limit_s if args.time_limit_s is not None else slowest + sc.free_vibration_s + 2.0
        self.travel_margin_m = (args.travel_margin_m if args.travel_margin_m is not None
                                else float(self.v_max.max()) * self.time_limit_s + 10.0)
        self.s_bound = s_back + self.length_m + float(self.vehicle_length.max()) + self.travel_margin_m
        causes = (f"time_limit_s = {time_limit_s!r}" if args.time_limit_s is not None
                  else f"v_min_kmh = {v_min_kmh!r}, max_entry_delay_s = {max_entry_delay_s!r} (they set time_limit_s)")
        if args.travel_margin_m is not None:
            causes = f"travel_margin_m = {travel_margin_m!r}, {causes}"
        check_episode_size(self.control_interval, self.time_limit_s, self.s_bound + self.travel_margin_m, causes)
        if args.time_limit_s is None and self.control_interval > self.time_limit_s:
            raise ValueError(f"control_interval = {control_interval!r}: expected a number <= {self.time_limit_s:g} "
                             f"(the episode's time limit, s)")

        # one system for every member: the same road samples and tables; resets rewrite the travel only
        system = assemble([sc] * self.B, bridge=self.bridge, vehicles=self.vehicles,
                          travel_margin_m=self.travel_margin_m)
        kin = system.kin                   # two segments: the previous and the current piece
        system.kin = kin._replace(**{f: np.repeat(getattr(kin, f)[:, :, :1], 2, axis=2).copy()
                                     for f in SEGMENT_FIELDS})
        self.system = system
        names = [e.name for e in self.effects]
        ref = static_envelope(assemble([sc], bridge=self.bridge, vehicles=self.vehicles), 0)
        if sc.search.reference_static:
            ref = np.array([float(sc.search.reference_static.get(n, r)) for n, r in zip(names, ref)])
        self.reference = np.asarray(ref, float)
        # a side-specific name ("name:negative") selects its effect; the running objective takes
        # the side of the larger static magnitude, the final one (collect_results) the named side
        wanted = {effect_side(n)[0] for n in sc.search.effects}
        self.chosen = np.array([not wanted or n in wanted for n in names])
        self.layout = self.system.layout
        self.E = len(self.effects)
        self.wheel_slices = self.system.wheel_slices
        self.static_load = self.system.tables.vehicle.static_load
        self.knot_capacity = int(math.ceil(self.time_limit_s / self.control_interval)) + 3
        self._allocate()

    # ------------------------------------------------------------ spaces
    @property
    def n_actions(self) -> int:
        return 2 * self.nv

    @functools.cached_property
    def _bounds(self):
        return self.observation_bounds()

    def observation_bounds(self):
        nv, N, E = self.nv, self.layout.n_modes, self.E
        low = np.concatenate([np.full(nv, -self.s_bound), np.zeros(nv), np.full(2 * N, -STATE_BOUND),
                              np.full(E, -EFFECT_BOUND), np.zeros(2 * nv), [0.0]])
        high = np.concatenate([np.full(nv, self.s_bound), np.full(nv, float(self.v_max.max())),
                               np.full(2 * N, STATE_BOUND), np.full(E, EFFECT_BOUND),
                               np.full(2 * nv, FORCE_RATIO_BOUND), [self.time_limit_s]])
        return low.astype(np.float32), high.astype(np.float32)

    # ------------------------------------------------------------ state
    def _allocate(self):
        from ..solver.fixed_step import Monitor

        B, nv = self.B, self.nv
        self.y = self.system.initial_state()
        self.t = self.system.t0_s.copy()
        self.t0 = self.t.copy()
        self.steps_left = np.zeros(B, np.int64)
        self.steps_done = np.zeros(B, np.int64)
        self.final_steps = np.full(B, -1, np.int64)
        self.leave_time = np.full((B, nv), np.nan)
        self.entry_s = np.tile(self.nominal_entry, (B, 1))
        self.initial_speeds_mps = np.zeros((B, nv))
        self.prev_objective = np.zeros(B)
        self.monitor = Monitor.empty(B, self.E, self.system.n_wheels)
        self.knots_s = np.zeros((B, self.knot_capacity, nv))
        self.knots_v = np.zeros((B, self.knot_capacity, nv))
        self.n_knots = np.zeros(B, np.int64)
        self.last_acc = np.zeros((B, nv))
        self.n_commands = np.zeros(B, np.int64)
        self.done = np.ones(B, bool)

    def _plan(self, members, speeds, entries):
        """Write the open-loop constant-speed travel of ``members`` with these
        speeds (m/s) and entry times (s), (m, nv): their start time and segments."""
        from ..coupling.system import Placement, plan_travel
        from ..simulation import lateral_position

        sc = self.scenario
        rows = [[Placement(float(speeds[i, v]), float(entries[i, v]), sc.vehicles[v].direction,
                           lateral_position(sc, v, self.bridge)) for v in range(self.nv)] for i in range(len(members))]
        travel = plan_travel(self.vehicles, rows, self.length_m, sc.approach_length_m, sc.free_vibration_s)
        kin = self.system.kin
        for f in SEGMENT_FIELDS:                    # both segments: the planned constant-speed travel
            getattr(kin, f)[members] = getattr(travel, f)
        kin.n_seg[members] = 1
        self.t[members] = travel.t0_s
        self.t0[members] = travel.t0_s
        self.entry_s[members] = entries

    def reset(self, members, rngs) -> np.ndarray:
        """Start new episodes for ``members`` (indices), drawing random initial
        speeds from ``rngs`` (one generator per member) if ``randomize``."""
        members = np.asarray(members, np.int64)
        if self.randomize:
            speeds = np.array([rng.uniform(self.v_min, self.v_max) for rng in rngs]).reshape(len(members), self.nv)
        else:
            nominal = np.clip([v.speed_mps for v in self.scenario.vehicles], self.v_min, self.v_max)
            speeds = np.tile(nominal, (len(members), 1))
        self.initial_speeds_mps[members] = speeds
        self._plan(members, speeds, np.tile(self.nominal_entry, (len(members), 1)))
        self.y[members] = 0.0
        m = self.monitor
        for arr, value in ((m.dyn_max, -np.inf), (m.dyn_min, np.inf), (m.st_max, -np.inf), (m.st_min, np.inf),
                           (m.dyn_max_t, np.nan), (m.dyn_min_t, np.nan), (m.st_max_t, np.nan), (m.st_min_t, np.nan),
                           (m.force_max_N, -np.inf), (m.force_min_N, np.inf), (m.lift_off, False),
                           (m.diverged_at, np.nan), (m.last_dyn, 0.0), (m.last_st, 0.0), (m.last_force, 0.0)):
            arr[members] = value
        self.steps_done[members] = 0
        self.final_steps[members] = -1
        self.leave_time[members] = np.nan
        self.prev_objective[members] = 0.0
        self.n_knots[members] = 0
        self.n_commands[members] = 0
        self.last_acc[members] = 0.0
        self.done[members] = False
        return self.observe()[members]

    # ------------------------------------------------------------ step
    def _first_step_entries(self, actions):
        first = np.flatnonzero((self.steps_done == 0) & ~self.done)
        if first.size and self.max_entry_delay_s > 0.0:
            delay = np.clip(actions[first, self.nv:], -1.0, 1.0) * self.max_entry_delay_s
            self._plan(first, self.initial_speeds_mps[first], self.nominal_entry[None, :] + delay)

    def command_time(self) -> np.ndarray:
        """Time (s) at which the next command starts, per member: the member's
        time, or one solver step later while the last step of the previous
        interval is pending (``t + dt`` is the integrator's own next time)."""
        return np.where(self.n_commands > 0, self.t + self.dt_s, self.t)

    def _command(self, actions):
        """Start the commanded dv/ds piece of every live member at its command
        time: the chain keeps the previous piece (before it) and the new one;
        record the knot."""
        from ..coupling.system import travel_state

        kin = self.system.kin
        t_cmd = self.command_time()
        s, v, _ = travel_state(kin, t_cmd)
        T = self.control_interval
        acc = np.clip(np.clip(actions[:, :self.nv], -1.0, 1.0) * self.max_accel, self.acc_low, self.acc_high)
        if self.max_jerk is not None:
            step = self.max_jerk * T
            acc = np.clip(acc, self.last_acc - step, self.last_acc + step)
        g = travel_slope(acc, v, T, self.v_min, self.v_max)
        g = np.where(np.isfinite(self.leave_time), 0.0, g)
        live = ~self.done
        for f in SEGMENT_FIELDS:                    # the current piece becomes the previous one
            arr = getattr(kin, f)
            arr[live, :, 0] = arr[live, :, 1]
        kin.seg_t[live, :, 1] = t_cmd[live, None]
        kin.seg_s[live, :, 1] = s[live]
        kin.seg_v[live, :, 1] = v[live]
        kin.seg_a[live, :, 1] = 0.0
        kin.seg_g[live, :, 1] = g[live]
        kin.n_seg[live] = 2
        self.last_acc[live] = (g * v)[live]
        self.n_commands[live] += 1
        self._add_knots(np.flatnonzero(live), s, v)

    def _add_knots(self, members, s, v):
        k = np.minimum(self.n_knots[members], self.knot_capacity - 1)
        self.knots_s[members, k] = s[members]
        self.knots_v[members, k] = v[members]
        self.n_knots[members] = k + 1

    def _update_leaving(self, s):
        """Record the times at which vehicles (travel ``s`` (B, nv) now) left."""
        kin = self.system.kin
        s_leave = self.length_m + self.vehicle_length[None, :]
        new = np.isnan(self.leave_time) & (s >= s_leave) & ~self.done[:, None]
        if not new.any():
            return self._update_final_steps()
        current = s_leave >= kin.seg_s[:, :, 1]                         # it left on the current piece
        at = lambda f: np.where(current, getattr(kin, f)[:, :, 1], getattr(kin, f)[:, :, 0])  # noqa: E731
        with np.errstate(invalid="ignore"):
            tau = time_to_travel(s_leave - at("seg_s"), at("seg_v"), at("seg_g"))
        self.leave_time = np.where(new, at("seg_t") + tau, self.leave_time)
        self._update_final_steps()

    def _update_final_steps(self):
        known = np.all(np.isfinite(self.leave_time), axis=1) & (self.final_steps < 0) & ~self.done
        for b in np.flatnonzero(known):
            t_end = float(self.leave_time[b].max()) + self.scenario.free_vibration_s
            self.final_steps[b] = max(int(math.ceil((t_end - self.t0[b]) / self.dt_s - 1e-9)), int(self.steps_done[b]))

    def step(self, actions) -> StepResult:
        """One control interval for every live member (``actions`` (B, 2 nv)).
        Members that are done keep their state (their rows are not meaningful)."""
        from ..coupling.system import travel_state
        from ..solver.fixed_step import advance

        actions = np.asarray(actions, float).reshape(self.B, self.n_actions)
        self._first_step_entries(actions)
        self._command(actions)
        n = self.steps_per_action
        # every interval's last step waits for the next command (its last stage, on the
        # command time, already sees the next piece - as in the open-loop replay)
        target = self.n_commands * n - 1
        known = self.final_steps >= 0
        target = np.where(known & (self.final_steps <= target + 1), self.final_steps, target)
        self.steps_left[:] = np.where(self.done, 0, np.maximum(target - self.steps_done, 0))
        before = self.steps_left.copy()
        advance(self.system, self.y, self.t, n, self.steps_left, self.monitor, None, observe_end=True)
        self.steps_done += before - self.steps_left
        diverged = np.isfinite(self.monitor.diverged_at) & ~self.done
        travel = travel_state(self.system.kin, self.t)             # (s, v, a) after the interval
        self._update_leaving(travel[0])
        finished = (self.final_steps >= 0) & (self.steps_done >= self.final_steps) & ~self.done
        terminated = finished | diverged
        dafs, d, p = self.running(final=terminated)
        objective = np.nan_to_num(d if self.objective == "daf" else p, nan=0.0)
        objective = np.where(diverged, self.prev_objective, objective)
        reward = np.where(diverged | self.done, 0.0, objective - self.prev_objective)
        self.prev_objective = np.where(self.done, self.prev_objective, objective)
        truncated = ~terminated & ~self.done & (self.t - self.t0 >= self.time_limit_s - 1e-9)
        ending = terminated | truncated
        s, v, _ = travel
        self._add_knots(np.flatnonzero(ending & ~diverged), s, v)
        info = {"objective": objective.copy(), "daf": d, "peak": p, "daf_per_effect": dafs,
                "speed_kmh": v * 3.6, "acceleration_mps2": self.last_acc.copy(), "time_s": self.t.copy(),
                "vehicles_left": np.isfinite(self.leave_time).sum(axis=1), "diverged": diverged,
                "entry_time_s": self.entry_s.copy()}
        self.done |= ending
        return StepResult(self.observe(travel), reward, terminated, truncated, info)

    # ------------------------------------------------------------ outputs
    def running(self, final):
        """Running DAF per effect (B, E) and the DAF / peak objectives (B,) (NaN: none yet)."""
        m, E = self.monitor, self.E
        st, dyn = signed_extremes(m.dyn_max[:, :E], m.dyn_min[:, :E], m.st_max[:, :E], m.st_min[:, :E])
        dyn = np.where(np.isfinite(dyn), dyn, 0.0)
        st = np.where(np.isfinite(st), st, 0.0)
        dafs = daf_of(st, dyn)
        guard = np.abs(st) >= DAF_GUARD * np.abs(self.reference)
        dafs = np.where(np.asarray(final)[:, None] | guard, dafs, np.nan)
        finite = lambda a: np.where(np.isfinite(a), a, 0.0)  # noqa: E731
        peaks = peak_ratio(finite(m.dyn_max[:, :E]), finite(m.dyn_min[:, :E]), self.reference)
        return dafs, _nanmax_rows(dafs[:, self.chosen]), _nanmax_rows(peaks[:, self.chosen])

    def observe(self, travel=None) -> np.ndarray:
        """Observations of every member (B, n_obs), clipped to the bounds
        (``travel``: :func:`~vbi_env.coupling.system.travel_state` at the
        members' times, if the caller has it)."""
        from ..coupling.system import travel_state

        s, v, _ = travel_state(self.system.kin, self.t) if travel is None else travel
        lay = self.layout
        ratio = self.monitor.last_force / np.where(self.static_load > 0, self.static_load, 1.0)
        fmin = np.stack([ratio[:, sl].min(axis=1) if sl.stop > sl.start else np.ones(self.B)
                         for sl in self.wheel_slices], axis=1)
        fmax = np.stack([ratio[:, sl].max(axis=1) if sl.stop > sl.start else np.ones(self.B)
                         for sl in self.wheel_slices], axis=1)
        ref = np.where(np.abs(self.reference) > 0, np.abs(self.reference), 1.0)
        eff = self.monitor.last_dyn[:, :self.E] / ref
        obs = np.concatenate([s, v, self.y[:, lay.bridge_q], self.y[:, lay.bridge_v], eff, fmin, fmax,
                              (self.t - self.t0)[:, None]], axis=1)
        low, high = self._bounds                    # fixed at construction
        return np.clip(np.nan_to_num(obs, nan=0.0), low, high).astype(np.float32)

    # ------------------------------------------------------------ replay
    def episode_overrides(self, b: int) -> dict:
        """Scenario overrides that replay member ``b``'s episode open loop: each
        vehicle's driven ``speed_profile`` (km/h; a knot at every command and at
        the end), the entry time at which that profile reaches travel 0, and
        the env's reference static extremes (so ``peak`` means the same)."""
        from ..coupling.speed_profile import time_at_travel

        n = int(self.n_knots[b])
        ov = {}
        for i in range(self.nv):
            pts = _strictly_increasing([[float(s), float(v) * 3.6]
                                        for s, v in zip(self.knots_s[b, :n, i], self.knots_v[b, :n, i])])
            ov[f"vehicles.{i}.speed_profile"] = pts
            # the first knot is at the first command (time t0); the entry time is when the
            # driven profile reaches travel 0
            mps = [(x, kmh / 3.6) for x, kmh in pts]
            ov[f"vehicles.{i}.entry_time"] = float(self.t0[b] - time_at_travel(mps, pts[0][0]))
        ov["search.reference_static"] = {e.name: float(r) for e, r in zip(self.effects, self.reference)}
        return ov

    def episode_scenario(self, b: int) -> Scenario:
        """Member ``b``'s episode as a scenario (:meth:`episode_overrides`)."""
        return with_overrides(self.scenario, self.episode_overrides(b))


def _strictly_increasing(points):
    """Drop knots that do not advance the travel (a zero-length last interval)."""
    out = []
    for p in points:
        if not out or p[0] > out[-1][0]:
            out.append(p)
    if len(out) == 1:
        out.append([out[0][0] + 1.0, out[0][1]])
    return out


def _nanmax_rows(values):
    """Row-wise max ignoring NaN; NaN where a row has none."""
    values = np.asarray(values, float)
    if values.shape[1] == 0:
        return np.full(values.shape[0], np.nan)
    has = np.isfinite(values).any(axis=1)
    return np.where(has, np.max(np.where(np.isfinite(values), values, -np.inf), axis=1), np.nan)
