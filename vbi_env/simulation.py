"""The Python API: one crossing (:func:`simulate`) or many (:func:`simulate_batch`).

Crossings that share the bridge, the vehicle types and the effects are
integrated together in one batched call; others are grouped automatically.
"""
from __future__ import annotations

import json
import sys
import time
from collections.abc import Iterable, MutableMapping
from dataclasses import dataclass, field

import numpy as np

from .bridge import Effect, build_bridge
from .coupling.system import CoupledSystem, Placement, build_system
from .driveby import driveby_history
from .effects.daf import TINY, daf, nanmax_or_none, peak_ratio, signed_extremes
from .errors import DivergenceError, ScenarioError
from .road import build_road
from .scenario import Scenario, warn_speed
from .solver.fixed_step import History, Monitor, advance
from .solver.step_size import StepChoice, choose_dt, crossing_sources, fixed_step, stability_limit
from .validation import Where, short_repr as _short_repr
from .vehicles import load_vehicle


#: The Danish code's dynamic factor for both vehicles of the Kirkegaard et al. (1997) study.
CODE_DYNAMIC_FACTOR = 1.25


@dataclass
class Result:
    """Outcome of one crossing.

    ``lift_off`` is True when a wheel on the deck lost contact (unilateral
    contact only; with bilateral contact a tensile wheel force shows as a
    negative ``wheel_force_min_N``).  ``effects`` is a list of dicts with keys ``name, kind, x, y,
    static_extreme, dynamic_extreme, daf`` (SI units, DAF None when the
    effect never carries static load).  ``history`` (if recorded) holds the
    sampled time histories: ``time_s, state, wheel_force_N, wheel_x_m,
    effect_dyn, effect_static`` and the drive-by outputs of
    :class:`vbi_env.driveby.DriveByHistory` (``wheel_acc_mps2``,
    ``body_acc_mps2``, ``contact_deflection_m``, ``vehicle_acc``,
    ``body_names``); ``system`` the assembled arrays (for recording).
    """

    scenario: Scenario
    effects: list
    daf_max: float | None
    objective: float | None
    objective_name: str
    peak: float | None
    wheel_force_max_N: float
    wheel_force_min_N: float
    lift_off: bool
    n_steps: int
    sim_time_s: float
    wall_time_s: float
    damping_ratio: list
    history: dict | None = None
    system: CoupledSystem | None = field(default=None, repr=False)
    member: int = 0

    def to_dict(self) -> dict:
        """The ``vbi run --json`` object (its keys are listed in the docs, Outputs)."""
        return {
            "scenario": self.scenario.name,
            "effects": self.effects,
            "daf_max": self.daf_max,
            "objective": self.objective,
            "objective_name": self.objective_name,
            "daf": self.daf_max,
            "peak": self.peak,
            "wheel_force_max_N": self.wheel_force_max_N,
            "wheel_force_min_N": self.wheel_force_min_N,
            "lift_off": self.lift_off,
            "n_steps": self.n_steps,
            "dt_s": self.scenario.step.dt_s,
            "dt_limited_by": self.scenario.step.limited_by,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "damping_ratio": self.damping_ratio,
            "code_dynamic_factor": CODE_DYNAMIC_FACTOR,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict())


# ------------------------------------------------------------------ assembly
def scenario_effects(sc: Scenario, bridge) -> list[Effect]:
    """The scenario's effects, or the defaults (deflection and moment at each span midpoint,
    moment over each interior support) on the lane lines."""
    if sc.effects:
        return [Effect(e["name"], e["kind"], e["x"], e["y"]) for e in sc.effects]
    return bridge.default_effects([lateral_position(sc, i, bridge) for i in range(len(sc.vehicles))])


def lateral_position(sc: Scenario, i: int, bridge) -> float:
    lat = sc.vehicles[i].lateral_position_m
    return bridge.width_m / 2.0 if lat is None else lat


def entry_times_s(specs, lengths_m) -> list[float]:
    """Entry time (s) of each vehicle: its ``entry_time``, or for a platoon
    follower (``gap_m``) the moment its leader's last axle is ``gap_m`` past
    the entry end.  With the leader's entry time ``t_L``, constant speed
    ``v_L`` and length ``l_L`` (front to last axle), its last axle is
    ``v_L (t - t_L) - l_L`` past the entry end at time ``t``, so
    ``t_N = t_L + (gap_m + l_L) / v_L``.  ``lengths_m``: per vehicle (m)."""
    times: list[float] = []
    for i, v in enumerate(specs):
        if v.gap_m is None:
            times.append(v.entry_time_s)
        else:
            leader = specs[i - 1]
            times.append(times[i - 1] + (v.gap_m + lengths_m[i - 1]) / leader.speed_mps)
    return times


def placements(sc: Scenario, bridge, vehicles=None) -> list[Placement]:
    """Speed, entry time, direction and lateral position of each vehicle;
    ``vehicles`` (the scenario's VehicleModels) are built if a platoon
    follower needs its leader's length and none are given."""
    if vehicles is None and any(v.gap_m is not None for v in sc.vehicles):
        vehicles = vehicle_models(sc)
    lengths = [m.length_m for m in vehicles] if vehicles is not None else [0.0] * len(sc.vehicles)
    return [Placement(v.speed_mps, t, v.direction, lateral_position(sc, i, bridge), v.speed_profile)
            for i, (v, t) in enumerate(zip(sc.vehicles, entry_times_s(sc.vehicles, lengths)))]


def vehicle_models(sc: Scenario):
    return [load_vehicle(v.type, v.params, sc.base_dir, Where(f"vehicles.{i}.params", sc.origins))
            for i, v in enumerate(sc.vehicles)]


def _group_key(sc: Scenario) -> str:
    return json.dumps([sc.bridge, [(v.type, v.params) for v in sc.vehicles], sc.effects, str(sc.base_dir),
                       sc.dt_s, sc.contact, sc.friction, sc.friction_velocity_mps, sc.n_iter, sc.approach_length_m,
                       sc.free_vibration_s], sort_keys=True, default=str)


def scenario_step(sc: Scenario) -> StepChoice:
    """The time step of a crossing: ``solver.dt`` when the scenario gives a number,
    else (``"auto"``) the largest step that meets ``solver.rtol`` on its effects
    (:func:`vbi_env.solver.step_size.choose_dt`), from its bridge modes, vehicle
    modes, road content at its speeds, effects and friction law."""
    if sc.fixed_dt_s is not None:
        return fixed_step(sc.fixed_dt_s)
    bridge = shared_bridge(sc)
    vehicles = vehicle_models(sc)
    speeds = [s for v in sc.vehicles for s in (v.speed_mps, *(p[1] for p in v.speed_profile))]
    kinds = [e["kind"] for e in sc.effects] or _default_effect_kinds(bridge)
    sources = crossing_sources(bridge, vehicles, speeds, shared_roads([sc]), kinds, sc.friction)
    friction_rate = _stable_rate(vehicles, sc.friction_velocity_mps) if sc.friction == "smooth" else 0.0
    stability = stability_limit([_stable_rate(vehicles, 0.0)], bridge.omega, sc.friction, friction_rate)
    return choose_dt(sources, sc.rtol, stability)


def _default_effect_kinds(bridge) -> list:
    """The kinds of the bridge's default effects, kept on the (shared) bridge."""
    kinds = bridge.__dict__.get("_vbi_default_effect_kinds")
    if kinds is None:
        kinds = bridge.__dict__["_vbi_default_effect_kinds"] = sorted(
            {e.kind for e in bridge.default_effects([bridge.width_m / 2])})
    return kinds


def _stable_rate(vehicles, v_reg_mps: float) -> float:
    """:func:`~vbi_env.coupling.system.max_stable_rate` of the vehicles, kept on each
    (shared, read-only) model per regularisation velocity."""
    from .coupling.system import max_stable_rate

    rates = []
    for v in vehicles:
        store = v.__dict__.setdefault("_vbi_stable_rate", {})
        if v_reg_mps not in store:
            store[v_reg_mps] = max_stable_rate([v], v_reg_mps)
        rates.append(store[v_reg_mps])
    return max(rates, default=0.0)


def bridge_cache_key(sc: Scenario) -> str:
    """Key under which a built bridge can be reused for another scenario."""
    return json.dumps([sc.bridge, str(sc.base_dir)], sort_keys=True, default=str)


def assemble(scenarios: list[Scenario], bridge=None, vehicles=None, travel_margin_m: float = 1.0) -> CoupledSystem:
    """Build one batched system from compatible scenarios (same group key).

    ``bridge`` / ``vehicles`` may pass prebuilt objects; ``travel_margin_m``
    extends the sampled road beyond the nominal travel (closed-loop control).
    """
    sc0 = scenarios[0]
    bridge = bridge or shared_bridge(sc0)
    vehicles = vehicles or vehicle_models(sc0)
    for sc in scenarios:
        warn_speed(sc, vehicles)
    return build_system(
        bridge, vehicles, [placements(sc, bridge, vehicles) for sc in scenarios],
        shared_roads(scenarios), scenario_effects(sc0, bridge),
        dt_s=sc0.dt_s, approach_length_m=sc0.approach_length_m, free_vibration_s=sc0.free_vibration_s,
        contact=sc0.contact, friction=sc0.friction, friction_velocity_mps=sc0.friction_velocity_mps,
        n_iter=sc0.n_iter, travel_margin_m=travel_margin_m, names=[sc.name for sc in scenarios])


#: Built roads kept per process (with their sampled blocks): a search or a
#: closed-loop env samples its road once, not per batch or per episode.
ROAD_CACHE_SIZE = 8


def shared_roads(scenarios) -> list:
    """One road object per distinct ``[road]`` table, shared by the scenarios
    that use it (so a batch samples a common road once) and kept for the next
    batches in a bounded in-memory store."""
    from .cache import bounded_store

    built = bounded_store("roads", ROAD_CACHE_SIZE)
    out = []
    for sc in scenarios:
        key = json.dumps([sc.road, str(sc.base_dir)], sort_keys=True, default=str)
        if key not in built:
            built[key] = build_road(sc.road_config, sc.base_dir)
        out.append(built[key])
    return out


# ---------------------------------------------------------------- envelope
def static_envelope(system: CoupledSystem, member: int = 0, n_positions: int = 801, both_sides: bool = False):
    """Design static envelope per effect: for each vehicle crossing alone at
    crawl speed on its lane, the extreme static effect; summed over the
    vehicles with the sign of the larger-magnitude sum (all vehicles at their
    worst positions at once - an upper bound of the simultaneous static
    effect).  Shape (E,); ``both_sides``: the (positive, negative) envelopes."""
    V, Bt, Ef, K = system.tables.vehicle, system.tables.bridge, system.tables.effect, system.kin
    L = Bt.length
    influence = Ef.influence                    # (line, x, effect) on the deck grid x = k L / (n - 1)
    n = influence.shape[1]
    hi = np.zeros(influence.shape[2])
    lo = np.zeros_like(hi)
    for v, sl in enumerate(system.wheel_slices):
        xi = V.wheel_xi[sl]
        s = np.linspace(0.0, L - xi.min(), n_positions)
        x = K.x_entry[member, v] + K.direction[member, v] * (s[:, None] + xi[None, :])   # (P, w)
        on = (x >= 0) & (x <= L)
        # linear interpolation of every effect at once: cell and fraction of each (position, wheel)
        g = np.clip(x * ((n - 1) / L), 0.0, n - 1.0)
        cell = np.minimum(g.astype(np.int64), n - 2)
        frac = (g - cell)[..., None]
        lines = K.wheel_line[member, sl][None, :]
        values = (1.0 - frac) * influence[lines, cell] + frac * influence[lines, cell + 1]    # (P, w, E)
        total = np.einsum("pwe,pw->pe", values, on * V.static_load[sl])
        hi += np.maximum(total.max(axis=0), 0.0)
        lo += np.minimum(total.min(axis=0), 0.0)
    return np.where(np.abs(hi) >= np.abs(lo), hi, lo) if not both_sides else (hi, lo)


def front_axle_x(system: CoupledSystem, member: int, t_s: np.ndarray) -> np.ndarray:
    """Front-axle positions x (m, bridge frame) of every vehicle of ``member``
    at times ``t_s`` (T,): shape (T, nv)."""
    from .coupling.system import travel_state

    K = system.kin
    t_s = np.atleast_1d(np.asarray(t_s, float))
    s, _, _ = travel_state(K, t_s, np.full(t_s.size, member, dtype=np.int64))
    return K.x_entry[member] + K.direction[member] * s


def side_results(system: CoupledSystem, monitor: Monitor, member: int, hi: np.ndarray, lo: np.ndarray) -> list:
    """Per effect, the ``positive`` and ``negative`` sides (``vbi run --json``): static
    and dynamic extreme of that sign, their DAF, the peak against the static
    envelope of that sign, the time of the dynamic extreme and every vehicle's
    front-axle position then."""
    b = member
    sides = []
    times = np.concatenate([monitor.dyn_max_t[b], monitor.dyn_min_t[b]])
    ok = np.isfinite(times)
    x_front = np.full((times.size, system.kin.direction.shape[1]), np.nan)
    if ok.any():
        x_front[ok] = front_axle_x(system, b, times[ok])
    E = len(system.effects)
    for i in range(E):
        entry = {}
        for k, (name, st, dyn, ref) in enumerate((
                ("positive", monitor.st_max[b, i], monitor.dyn_max[b, i], hi[i]),
                ("negative", monitor.st_min[b, i], monitor.dyn_min[b, i], lo[i]))):
            sign = 1.0 if name == "positive" else -1.0
            loaded = sign * st > TINY
            d = float(daf(st, dyn)) if loaded else np.nan
            p = float(dyn / ref) if sign * ref > TINY else np.nan
            row = k * E + i
            entry[name] = {"static_extreme": float(st), "dynamic_extreme": float(dyn),
                           "daf": None if not np.isfinite(d) else d, "peak": None if not np.isfinite(p) else p,
                           "reference_static": float(ref),
                           "time_s": None if not ok[row] else float(times[row]),
                           "front_axle_x_m": None if not ok[row] else [float(v) for v in x_front[row]]}
        sides.append(entry)
    return sides


# ------------------------------------------------------------------ results
def collect_results(scenarios, system: CoupledSystem, monitor: Monitor, wall_s: float,
                    history: History | None) -> list[Result]:
    """One :class:`Result` per member of an integrated batch.

    Parameters
    ----------
    scenarios : list of Scenario
        The batch members, in the order of ``system``.
    system : CoupledSystem
        The assembled batch.
    monitor : Monitor
        Extremes gathered by :func:`vbi_env.solver.fixed_step.advance`.
    wall_s : float
        Wall time (s) reported per crossing.
    history : History or None
        Recorded time histories (None: results without ``history``).

    Raises
    ------
    DivergenceError
        A member diverged or produced non-finite effects.
    """
    st, dyn = signed_extremes(monitor.dyn_max, monitor.dyn_min, monitor.st_max, monitor.st_min)
    dafs = daf(st, dyn)
    names = [e.name for e in system.effects]
    out = []
    envelopes: dict = {}        # members placed alike (lanes, directions, entry ends) share one envelope
    for b, sc in enumerate(scenarios):
        if np.isfinite(monitor.diverged_at[b]):
            raise DivergenceError(
                f"scenario '{sc.name}' diverged at t = {monitor.diverged_at[b]:.3f} s; "
                f"try a smaller solver.dt (e.g. {sc.dt_s / 4:g} s)")
        if not (np.all(np.isfinite(dyn[b])) and np.all(np.isfinite(st[b]))):
            raise DivergenceError(f"scenario '{sc.name}' produced non-finite effects; try a smaller solver.dt")
        ref = sc.search.reference_static
        placement = tuple(np.asarray(a[b]).tobytes() for a in (system.kin.x_entry, system.kin.direction,
                                                                  system.kin.wheel_line))
        if placement not in envelopes:
            envelopes[placement] = static_envelope(system, b, both_sides=True)
        hi, lo = envelopes[placement]
        reference = (np.array([float(ref.get(n, np.nan)) for n in names]) if ref
                     else np.where(np.abs(hi) >= np.abs(lo), hi, lo))
        if ref:           # a given reference fixes the sign of its side
            hi = np.where(reference > 0, reference, hi)
            lo = np.where(reference < 0, reference, lo)
        peaks = peak_ratio(monitor.dyn_max[b], monitor.dyn_min[b], reference)
        sides = side_results(system, monitor, b, hi, lo)
        effects = [{
            "name": e.name, "kind": e.kind, "x": e.x_m, "y": e.y_m,
            "static_extreme": float(st[b, i]), "dynamic_extreme": float(dyn[b, i]),
            "daf": None if not np.isfinite(dafs[b, i]) else float(dafs[b, i]),
            "reference_static": float(reference[i]),
            "peak": None if not np.isfinite(peaks[i]) else float(peaks[i]),
            **sides[i],
        } for i, e in enumerate(system.effects)]
        daf_parts, peak_parts = objective_parts(sc, names, effects)
        daf_obj = nanmax_or_none(daf_parts)
        peak_obj = nanmax_or_none(peak_parts)
        hist = None
        if history is not None:
            n = int(history.count[b])
            hist = {"time_s": history.time_s[b, :n], "state": history.state[b, :n],
                    "wheel_force_N": history.wheel_force_N[b, :n], "wheel_x_m": history.wheel_x_m[b, :n],
                    "effect_dyn": history.effect_dyn[b, :n], "effect_static": history.effect_static[b, :n]}
            hist.update(driveby_history(system, b, hist)._asdict())
        fmax = monitor.force_max_N[b]
        fmin = monitor.force_min_N[b]
        out.append(Result(
            sc, effects, nanmax_or_none(dafs[b]), daf_obj if sc.search.objective == "daf" else peak_obj,
            sc.search.objective, peak_obj, float(fmax) if np.isfinite(fmax) else 0.0,
            float(fmin) if np.isfinite(fmin) else 0.0, bool(monitor.lift_off[b] and system.tables.options.unilateral),
            int(system.n_steps[b]),
            float(system.n_steps[b] * system.dt_s), wall_s, [float(z) for z in system.bridge.damping_ratio],
            hist, system, b))
    return out


def objective_parts(sc: Scenario, names: list, effects: list):
    """The DAFs and peaks the objective takes its max over: every effect, or
    the ``search.effects`` named (``name:positive`` / ``name:negative`` for one
    side of an effect)."""
    from .scenario import effect_side

    wanted = sc.search.effects or tuple(names)
    dafs, peaks = [], []
    for item in wanted:
        name, side = effect_side(item)
        if name not in names:
            raise ScenarioError(f"search.effects = {item!r}: expected one of the effect names {', '.join(names)}")
        e = effects[names.index(name)]
        part = e if side is None else e[side]
        dafs.append(np.nan if part["daf"] is None else part["daf"])
        peaks.append(np.nan if part["peak"] is None else part["peak"])
    return np.array(dafs, float), np.array(peaks, float)


def run_system(system: CoupledSystem, record_history: bool = False, backend: str = "cpu"):
    """Integrate an assembled batch to its end on ``backend`` (``"cpu"`` or
    ``"cuda"``); returns (Monitor, History|None)."""
    B = system.batch_size
    y = system.initial_state()
    t = system.t0_s.copy()
    steps_left = system.n_steps.copy()
    monitor = Monitor.empty(B, len(system.effects), system.n_wheels)
    history = (History.empty(B, int(steps_left.max()) + 1, system.n_state, system.n_wheels,
                             len(system.effects)) if record_history else None)
    # without a history nothing reads the vehicles once they have left the deck: the free vibration
    # after it integrates the bridge alone (the same extremes, bit for bit)
    advance(system, y, t, int(steps_left.max()), steps_left, monitor, history, observe_end=True,
            tail_bridge_only=not record_history, backend=backend)
    return monitor, history


def shared_bridge(sc: Scenario):
    """The scenario's bridge from the process-wide store
    (:func:`vbi_env.cache.bridge_store`; built on first use)."""
    from .cache import bridge_store

    bridges = bridge_store()
    key = bridge_cache_key(sc)
    if key not in bridges:
        bridges[key] = build_bridge(sc.bridge_config, sc.base_dir)
    return bridges[key]


def _check_scenario(name: str, sc) -> Scenario:
    if not isinstance(sc, Scenario):
        raise TypeError(f"{name} = {_short_repr(sc)}: expected a vbi_env.Scenario "
                        "(read a file with vbi_env.load_scenario(path))")
    return sc


def _check_bridge(name: str, bridge):
    from .bridge import ModalBridge

    if bridge is not None and not isinstance(bridge, ModalBridge):
        raise TypeError(f"{name} = {_short_repr(bridge)}: expected a built bridge (vbi_env.bridge.ModalBridge) or None")
    return bridge


def simulate(sc: Scenario, record_history: bool = True, bridge=None) -> Result:
    """Simulate one crossing.  ``bridge`` may pass a prebuilt bridge; else the
    process-wide one of :func:`shared_bridge` (with its sampled tables)."""
    _check_scenario("scenario", sc)
    _check_bridge("bridge", bridge)
    start = time.perf_counter()
    system = assemble([sc], bridge=bridge or shared_bridge(sc))
    monitor, history = run_system(system, record_history)
    return collect_results([sc], system, monitor, time.perf_counter() - start, history)[0]


def simulate_batch(scenarios, record_history: bool = False, bridges: dict | None = None,
                   progress: bool = False, backend: str = "cpu") -> list[Result]:
    """Simulate many crossings, batching compatible ones into one integration.

    Members are grouped by bridge, vehicle types, effects and solver settings,
    the time step included: with ``solver.dt = "auto"`` each member keeps its
    own step (so its result does not depend on the batch), and as auto steps
    are rungs of a ladder (``1 ms * 2^(k/4)``) members of nearby speeds share
    one group.  Results come back in input order.  ``bridges`` caches built bridges by
    their configuration (default: the process-wide store of
    :func:`shared_bridge`).  ``progress``: a tqdm bar over the groups on stderr.
    ``backend``: ``"cpu"`` (the CPU kernels) or ``"cuda"`` (one GPU thread per
    crossing, :mod:`vbi_env.solver.cuda`; the same results).
    """
    from .cache import bridge_store
    from .solver.fixed_step import check_backend

    check_backend(backend, available=True)

    if isinstance(scenarios, Scenario) or not isinstance(scenarios, Iterable) or isinstance(scenarios, (str, dict)):
        raise TypeError(f"scenarios = {_short_repr(scenarios)}: expected a list of vbi_env.Scenario")
    scenarios = list(scenarios)
    for i, sc in enumerate(scenarios):
        _check_scenario(f"scenarios[{i}]", sc)
    if bridges is not None and not isinstance(bridges, MutableMapping):
        raise TypeError(f"bridges = {_short_repr(bridges)}: expected a dict (a bridge cache) or None")
    bridges = bridge_store() if bridges is None else bridges
    groups: dict[str, list[int]] = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault(_group_key(sc), []).append(i)
    results: list = [None] * len(scenarios)
    group_list = list(groups.values())
    if progress and len(group_list) > 1:
        from tqdm import tqdm

        group_list = tqdm(group_list, desc="crossings (groups)", unit="group", file=sys.stderr)
    for idx in group_list:
        members = [scenarios[i] for i in idx]
        key = bridge_cache_key(members[0])
        if key not in bridges:
            bridges[key] = build_bridge(members[0].bridge_config, members[0].base_dir)
        start = time.perf_counter()
        system = assemble(members, bridge=bridges[key])
        monitor, history = run_system(system, record_history, backend)
        wall = (time.perf_counter() - start) / len(members)
        for i, r in zip(idx, collect_results(members, system, monitor, wall, history)):
            results[i] = r
    return results
