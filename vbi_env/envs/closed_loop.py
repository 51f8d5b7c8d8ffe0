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


class CrossingEpisodes:
    """``batch`` closed-loop crossings of one scenario (see the module docstring).

    Keywords as :class:`~vbi_env.envs.crossing.CrossingEnv`.  State per member:
    ``y`` (B, n_state), the running :class:`~vbi_env.solver.fixed_step.Monitor`
    rows, and :attr:`members` (:class:`~vbi_env.envs.bookkeeping.MemberArrays`:
    times, steps done, the vehicles' leave times, the knots of the driven speed
    profile, the last step's outputs), which the compiled bookkeeping of
    :mod:`vbi_env.envs.bookkeeping` updates in place.
    """

    def __init__(self, scenario, batch: int = 1, overrides: dict | None = None, control_interval: float = 0.1,
                 max_accel: float = 2.0, v_min_kmh: float = 10.0, v_max_kmh: float | None = None,
                 objective: str | None = None, randomize: bool = False, time_limit_s: float | None = None,
                 travel_margin_m: float | None = None, max_entry_delay_s: float = 1.0, mu: float = 0.8,
                 max_jerk: float | None = None, backend: str = "cpu"):
        from ..road import build_road
        from ..search.space import get_bridge
        from ..simulation import assemble, scenario_effects, static_envelope, vehicle_models
        from ..solver.fixed_step import check_backend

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
        self.backend = check_backend(backend, available=True)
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
        from .bookkeeping import member_arrays

        B, nv = self.B, self.nv
        self.y = self.system.initial_state()
        self.members = member_arrays(B, nv, self.E, self.knot_capacity, self._bounds[0].shape[0])
        self.members.t_s[:] = self.system.t0_s
        self.members.t0_s[:] = self.system.t0_s
        self.entry_s = np.tile(self.nominal_entry, (B, 1))
        self.initial_speeds_mps = np.zeros((B, nv))
        self.monitor = Monitor.empty(B, self.E, self.system.n_wheels)
        self.constants = self._constants()
        self._calls = _IntervalCalls(self)

    def _constants(self):
        from .bookkeeping import IntervalConstants

        lay = self.layout
        low, high = self._bounds
        return IntervalConstants(
            float(self.dt_s), float(self.control_interval), int(self.steps_per_action), float(self.max_accel),
            math.inf if self.max_jerk is None else float(self.max_jerk * self.control_interval), float(self.v_min),
            self.v_max.astype(float), self.acc_low.astype(float), self.acc_high.astype(float),
            self.length_m + self.vehicle_length, float(self.scenario.free_vibration_s), float(self.time_limit_s),
            self.reference, np.where(np.abs(self.reference) > 0, np.abs(self.reference), 1.0),
            DAF_GUARD * np.abs(self.reference), self.chosen.astype(np.bool_), self.objective == "daf",
            np.where(self.static_load > 0, self.static_load, 1.0).astype(float),
            np.array([sl.start for sl in self.wheel_slices], np.int64),
            np.array([sl.stop for sl in self.wheel_slices], np.int64),
            int(lay.bridge_q.start), int(lay.bridge_v.start), int(lay.n_modes), low, high)

    @property
    def done(self) -> np.ndarray:
        """(B,) bool: the member's episode has ended (until its next reset)."""
        return self.members.done

    @property
    def t(self) -> np.ndarray:
        """(B,) the members' times (s)."""
        return self.members.t_s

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
        self.members.t_s[members] = travel.t0_s
        self.members.t0_s[members] = travel.t0_s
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
        M = self.members
        for arr, value in ((M.steps_done, 0), (M.final_steps, -1), (M.leave_time_s, np.nan), (M.prev_objective, 0.0),
                           (M.n_knots, 0), (M.n_commands, 0), (M.last_acc_mps2, 0.0), (M.done, False)):
            arr[members] = value
        return self.observe()[members]

    # ------------------------------------------------------------ step
    def _first_step_entries(self, actions):
        M = self.members
        first = np.flatnonzero((M.steps_done == 0) & ~M.done)
        if first.size and self.max_entry_delay_s > 0.0:
            delay = np.clip(actions[first, self.nv:], -1.0, 1.0) * self.max_entry_delay_s
            self._plan(first, self.initial_speeds_mps[first], self.nominal_entry[None, :] + delay)

    def step(self, actions) -> StepResult:
        """One control interval for every live member (``actions`` (B, 2 nv)):
        the commands start (:func:`~vbi_env.envs.bookkeeping.start_interval`),
        one :func:`~vbi_env.solver.fixed_step.advance` call integrates every
        member, and :func:`~vbi_env.envs.bookkeeping.finish_interval` does the
        rest.  Members that are done keep their state (their rows are not
        meaningful)."""
        actions = np.ascontiguousarray(actions, float).reshape(self.B, self.n_actions)
        if not (actions.flags.writeable and actions.flags.aligned):     # the one array type the compiled calls take
            actions = actions.copy()
        self._first_step_entries(actions)
        M, calls = self.members, self._calls
        calls.start(actions)
        calls.advance(self.steps_per_action)
        calls.finish()
        info = {"objective": M.objective.copy(), "daf": M.daf.copy(), "peak": M.peak.copy(),
                "daf_per_effect": M.daf_per_effect.copy(), "speed_kmh": M.v_mps * 3.6,
                "acceleration_mps2": M.last_acc_mps2.copy(), "time_s": M.t_s.copy(),
                "vehicles_left": M.vehicles_left.copy(), "diverged": M.diverged.copy(),
                "entry_time_s": self.entry_s.copy()}
        return StepResult(M.obs.copy(), M.reward.copy(), M.terminated.copy(), M.truncated.copy(), info)

    # ------------------------------------------------------------ outputs
    def observe(self) -> np.ndarray:
        """Observations of every member (B, n_obs) at their times, clipped to the bounds
        (:func:`~vbi_env.envs.bookkeeping.observe`)."""
        self._calls.observe()
        return self.members.obs.copy()

    # ------------------------------------------------------------ replay
    def episode_overrides(self, b: int) -> dict:
        """Scenario overrides that replay member ``b``'s episode open loop: each
        vehicle's driven ``speed_profile`` (km/h; a knot at every command and at
        the end), the entry time at which that profile reaches travel 0, and
        the env's reference static extremes (so ``peak`` means the same)."""
        from ..coupling.speed_profile import time_at_travel

        M = self.members
        n = int(M.n_knots[b])
        ov = {}
        for i in range(self.nv):
            pts = _strictly_increasing([[float(s), float(v) * 3.6]
                                        for s, v in zip(M.knots_s[b, :n, i], M.knots_v[b, :n, i])])
            ov[f"vehicles.{i}.speed_profile"] = pts
            # the first knot is at the first command (time t0); the entry time is when the
            # driven profile reaches travel 0
            mps = [(x, kmh / 3.6) for x, kmh in pts]
            ov[f"vehicles.{i}.entry_time"] = float(M.t0_s[b] - time_at_travel(mps, pts[0][0]))
        ov["search.reference_static"] = {e.name: float(r) for e, r in zip(self.effects, self.reference)}
        return ov

    def episode_scenario(self, b: int) -> Scenario:
        """Member ``b``'s episode as a scenario (:meth:`episode_overrides`)."""
        return with_overrides(self.scenario, self.episode_overrides(b))


class _FixedTypes:
    """A compiled (numba) function called on arguments whose numba types never
    change: its first call goes through numba's dispatcher (which loads or
    compiles the overload), later calls go straight to that overload's entry
    point.  The dispatcher resolves the type of every argument on every call,
    and the episode's named tuples hold some 80 arrays: 10-20 us a call, three
    calls a control interval, against 100 solver steps of a lone member in
    about 1.4 ms.  The same machine code runs either way."""

    __slots__ = ("dispatcher", "entry")

    def __init__(self, dispatcher):
        self.dispatcher = dispatcher
        self.entry = None

    def __call__(self, *args):
        if self.entry is not None:
            return self.entry(*args)
        out = self.dispatcher(*args)
        sig = tuple(self.dispatcher.typeof_pyval(a) for a in args)
        overload = self.dispatcher.overloads.get(sig)
        self.entry = overload.entry_point if overload is not None else self.dispatcher
        return out


class _IntervalCalls:
    """The compiled calls of a control interval on the episodes' own arrays
    (the same objects for the episodes' life, so their types are fixed):
    :func:`~vbi_env.envs.bookkeeping.start_interval`, the integration
    (:func:`~vbi_env.solver.fixed_step.advance` of every member by up to
    ``n_steps`` steps with ``observe_end``, no history) and
    :func:`~vbi_env.envs.bookkeeping.finish_interval`, plus
    :func:`~vbi_env.envs.bookkeeping.observe`."""

    def __init__(self, episodes: "CrossingEpisodes"):
        from .bookkeeping import finish_interval, observe, start_interval

        self._episodes = episodes
        self._start, self._finish, self._observe = (_FixedTypes(start_interval), _FixedTypes(finish_interval),
                                                    _FixedTypes(observe))
        self._kernels: dict = {}
        self._advance_plan = None
        self._book = (episodes.system.kin, episodes.members, episodes.constants)
        self._mon = episodes.monitor.arrays()

    def start(self, actions) -> None:
        self._start(actions, *self._book)

    def finish(self) -> None:
        self._finish(self._episodes.y, self._mon, *self._book)

    def observe(self) -> None:
        self._observe(self._episodes.y, self._mon, *self._book)

    def advance(self, n_steps: int) -> None:
        """``advance(system, y, t, n_steps, steps_left, monitor, None, observe_end=True,
        tail_bridge_only=True)`` on the episodes' backend: once every vehicle of a
        member is past the deck for good (speeds never fall below ``v_min_kmh``),
        its remaining intervals integrate the bridge's free vibration alone, as an
        open-loop crossing does."""
        from ..solver.fixed_step import advance, advance_plan, planned_call

        ep = self._episodes
        if ep.backend != "cpu":
            advance(ep.system, ep.y, ep.members.t_s, n_steps, ep.members.steps_left, ep.monitor, None,
                    observe_end=True, tail_bridge_only=True, backend=ep.backend)
            return
        if self._advance_plan is None:      # the episodes' arrays are the same objects for their life
            self._advance_plan = advance_plan(ep.system, ep.y, ep.monitor, None, observe_end=True,
                                              tail_bridge_only=True)
        kernel, args = planned_call(self._advance_plan, ep.y, ep.members.t_s, n_steps, ep.members.steps_left)
        call = self._kernels.get(kernel)
        if call is None:
            call = self._kernels[kernel] = _FixedTypes(kernel)
        call(*args)


def _strictly_increasing(points):
    """Drop knots that do not advance the travel (a zero-length last interval)."""
    out = []
    for p in points:
        if not out or p[0] > out[-1][0]:
            out.append(p)
    if len(out) == 1:
        out.append([out[0][0] + 1.0, out[0][1]])
    return out

