"""Fixed-step classical Runge-Kutta (RK4) integration of a whole batch.

The members are dealt to one queue per core (:func:`worker_queues`: longest
first to the least loaded queue), and each core integrates its queue through
one block of at most :data:`~vbi_env.coupling.kernels.LANES` lanes
(:func:`block_width`); inside a block every loop runs over the lanes (SIMD).
A block is integrated in structure-of-arrays form (state ``(n, width)``); a
lane whose member has finished hands it back and takes the next member of
its queue, and lanes without a member (or with a diverged one) are frozen by
a mask, so a member's result never depends on which other members share its
batch, its block or its lane.

The stepper (:func:`rk4_step`) is separate from the right-hand side
(:func:`vbi_env.coupling.kernels.rhs`), as in scipy's ``rk_step``.  While
stepping, :func:`advance` keeps the running extremes of every effect
(dynamic and static, with their times), the extreme wheel forces on the
deck, the lift-off flag and, optionally, full histories.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import NamedTuple

import numba as nb
import numpy as np

from ..coupling.kernels import (FRICTION_COULOMB, LANES, coulomb_friction, effect_values, ix, lane_count, lanes_of,
                                make_stage_work_jit, make_time_part_jit, modal_acceleration, modal_effect, rhs,
                                segment_at, step_kernel, time_part)
from ..coupling.system import Tables
from ..errors import ScenarioError

#: |state| above this (m, rad, m/s, modal units) is a blown-up run.
DIVERGENCE_LIMIT = 1e3


@dataclass
class Monitor:
    """Running outputs of a batch, updated in place by :func:`advance`.

    Attributes (B = batch size, E = effects, W = wheels)
    ------------------------------------------------------
    dyn_max, dyn_min, st_max, st_min : (B, E) running extremes
    dyn_max_t, dyn_min_t, st_max_t, st_min_t : (B, E) times (s) at which they occurred
    force_max_N, force_min_N : (B,) extreme wheel force over wheels on the deck
    lift_off : (B,) bool, a wheel on the deck lost contact (F = 0)
    diverged_at : (B,) time (s) the state blew up, NaN while healthy
    last_dyn, last_st : (B, E) effect values at the last evaluated state
    last_force : (B, W) wheel forces at the last evaluated state
    """

    dyn_max: np.ndarray
    dyn_min: np.ndarray
    st_max: np.ndarray
    st_min: np.ndarray
    dyn_max_t: np.ndarray
    dyn_min_t: np.ndarray
    st_max_t: np.ndarray
    st_min_t: np.ndarray
    force_max_N: np.ndarray
    force_min_N: np.ndarray
    lift_off: np.ndarray
    diverged_at: np.ndarray
    last_dyn: np.ndarray
    last_st: np.ndarray
    last_force: np.ndarray

    @classmethod
    def empty(cls, batch: int, n_effects: int, n_wheels: int) -> "Monitor":
        e = max(n_effects, 1)
        nan = lambda: np.full((batch, e), np.nan)  # noqa: E731
        return cls(np.full((batch, e), -np.inf), np.full((batch, e), np.inf),
                   np.full((batch, e), -np.inf), np.full((batch, e), np.inf), nan(), nan(), nan(), nan(),
                   np.full(batch, -np.inf), np.full(batch, np.inf), np.zeros(batch, dtype=np.bool_),
                   np.full(batch, np.nan), np.zeros((batch, e)), np.zeros((batch, e)), np.zeros((batch, n_wheels)))

    def arrays(self) -> "MonitorArrays":
        return MonitorArrays(*(getattr(self, f.name) for f in fields(self)))


def _arrays_tuple(name: str, cls) -> type:
    """The NamedTuple of a dataclass's array fields, as the kernel sees them
    (numba compiles against named tuples, not dataclasses)."""
    return NamedTuple(name, [(f.name, np.ndarray) for f in fields(cls)])


MonitorArrays = _arrays_tuple("MonitorArrays", Monitor)


@dataclass
class History:
    """Sampled histories (one row per recorded step) of a batch."""

    time_s: np.ndarray          # (B, H)
    state: np.ndarray           # (B, H, n_state)
    wheel_force_N: np.ndarray   # (B, H, W)
    wheel_x_m: np.ndarray       # (B, H, W)
    effect_dyn: np.ndarray      # (B, H, E)
    effect_static: np.ndarray   # (B, H, E)
    count: np.ndarray           # (B,) rows filled

    @classmethod
    def empty(cls, batch: int, capacity: int, n_state: int, n_wheels: int, n_effects: int) -> "History":
        e = max(n_effects, 1)
        return cls(np.zeros((batch, capacity)), np.zeros((batch, capacity, n_state)),
                   np.zeros((batch, capacity, n_wheels)), np.zeros((batch, capacity, n_wheels)),
                   np.zeros((batch, capacity, e)), np.zeros((batch, capacity, e)), np.zeros(batch, dtype=np.int64))

    def arrays(self) -> "HistoryArrays":
        return HistoryArrays(*(getattr(self, f.name) for f in fields(self)))


HistoryArrays = _arrays_tuple("HistoryArrays", History)


class BlockWork(NamedTuple):
    """Scratch of one block: three time parts (t, t + dt/2, t + dt), the
    stage slopes and the observation buffers."""

    tp0: tuple
    tph: tuple
    tp1: tuple
    sw: tuple
    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    ytmp: np.ndarray
    dyn: np.ndarray
    st: np.ndarray
    s_v: np.ndarray
    v_v: np.ndarray


@nb.njit(cache=True, error_model="numpy")
def _block_work(S, n, n_effects, W):
    nv = S.vehicle.n_vehicles
    return BlockWork(make_time_part_jit(S, W), make_time_part_jit(S, W), make_time_part_jit(S, W),
                     make_stage_work_jit(S, W), np.empty((n, W)), np.empty((n, W)),
                     np.empty((n, W)), np.empty((n, W)), np.empty((n, W)),
                     np.empty((n_effects, W)), np.empty((n_effects, W)),
                     np.empty((nv, W)), np.empty((nv, W)))


@step_kernel
def rk4_step(y, dt, S, tp0, tph, tp1, sw, k1, k2, k3, k4, ytmp, active, lanes):
    """One classical RK4 step of the block in place (lanes with ``active`` False
    keep their state).  ``k1`` must already hold ``rhs`` at (t, y) with ``tp0``,
    the residual loop solved there; stages 2-4 reuse its residual deflection.
    With Coulomb friction, the step's friction forces are found from ``k1``
    (:func:`~vbi_env.coupling.kernels.coulomb_friction`, which adds them to
    it) and held over stages 2-4."""
    n = y.shape[0]
    W = lane_count(lanes, y.shape[1])
    h2 = 0.5 * dt
    if S.options.friction_law == FRICTION_COULOMB:
        coulomb_friction(y, k1, dt, S, sw, lanes)
    for i in range(n):
        for l in range(W):
            ytmp[i, l] = y[i, l] + h2 * k1[i, l]
    rhs(ytmp, k2, S, tph, sw, lanes, False)
    for i in range(n):
        for l in range(W):
            ytmp[i, l] = y[i, l] + h2 * k2[i, l]
    rhs(ytmp, k3, S, tph, sw, lanes, False)
    for i in range(n):
        for l in range(W):
            ytmp[i, l] = y[i, l] + dt * k3[i, l]
    rhs(ytmp, k4, S, tp1, sw, lanes, False)
    h6 = dt / 6.0
    for i in range(n):
        for l in range(W):
            if active[l]:
                y[i, l] = y[i, l] + h6 * (k1[i, l] + 2.0 * k2[i, l] + 2.0 * k3[i, l] + k4[i, l])


@nb.njit(cache=True, inline="always")
def _extremes(value, t, vmax, tmax, vmin, tmin):
    """Running ``(max, its time, min, its time)`` updated with ``value`` at ``t``."""
    if value > vmax:
        vmax, tmax = value, t
    if value < vmin:
        vmin, tmin = value, t
    return vmax, tmax, vmin, tmin


@nb.njit(cache=True, inline="always")
def _effect_extremes(mon, b, tl, dyn, st, l):
    """Member ``b``'s running effect extremes (and their times) and last values
    updated with the values ``dyn[:, l]``, ``st[:, l]`` at time ``tl``."""
    for e in range(dyn.shape[0]):
        d = dyn[e, l]
        s = st[e, l]
        mon.dyn_max[b, e], mon.dyn_max_t[b, e], mon.dyn_min[b, e], mon.dyn_min_t[b, e] = _extremes(
            d, tl, mon.dyn_max[b, e], mon.dyn_max_t[b, e], mon.dyn_min[b, e], mon.dyn_min_t[b, e])
        mon.st_max[b, e], mon.st_max_t[b, e], mon.st_min[b, e], mon.st_min_t[b, e] = _extremes(
            s, tl, mon.st_max[b, e], mon.st_max_t[b, e], mon.st_min[b, e], mon.st_min_t[b, e])
        mon.last_dyn[b, e] = d
        mon.last_st[b, e] = s


@step_kernel
def observe_state(t, yb, members, live, S, K, tp, F, dyn, st, mon, hist, record, lanes):
    """Outputs at one state of the block (``F`` evaluated at it): running
    extremes (and their times) and, if ``record``, a history row."""
    effect_values(yb, members, S, K, tp, F, dyn, st, lanes)
    ne = dyn.shape[0]
    nw = F.shape[0]
    last_force = mon.last_force
    fmax, fmin, lift = mon.force_max_N, mon.force_min_N, mon.lift_off
    on = tp.on
    for l in range(yb.shape[1]):
        if not live[l]:
            continue
        b = members[l]
        tl = t[l]
        _effect_extremes(mon, b, tl, dyn, st, l)
        hi = fmax[b]
        lo = fmin[b]
        lifted = lift[b]
        for w in range(nw):
            f = F[w, l]
            last_force[b, w] = f
            if on[w, l] == 1.0:
                hi = max(hi, f)
                lo = min(lo, f)
                lifted = lifted or f <= 0.0
        fmax[b] = hi
        fmin[b] = lo
        lift[b] = lifted
        if record:
            r = hist.count[b]
            if r < hist.time_s.shape[1]:
                hist.time_s[b, r] = tl
                for i in range(yb.shape[0]):
                    hist.state[b, r, i] = yb[i, l]
                for w in range(nw):
                    hist.wheel_force_N[b, r, w] = F[w, l]
                    hist.wheel_x_m[b, r, w] = tp.x_m[w, l]
                for e in range(ne):
                    hist.effect_dyn[b, r, e] = dyn[e, l]
                    hist.effect_static[b, r, e] = st[e, l]
                hist.count[b] = r + 1


@nb.njit(cache=True, inline="always")
def left_for_good(b, l, tl, S, K, tp):
    """Every wheel of member ``b`` (lane ``l`` of the time part ``tp`` at its
    time ``tl``) is past the deck's far end and stays there: no travel segment
    of a vehicle from the one at ``tl`` on can turn it back (each starts at a
    positive speed, and none is a constant deceleration, whose parabola would).
    The closed-loop env's next piece starts one step ahead of the interval's
    first step, so the segments ahead count too."""
    V = S.vehicle
    L = S.bridge.length
    for w in range(V.wheel_xi.shape[0]):
        x = tp.x_m[w, l]
        if K.direction[b, ix(V.wheel_vehicle[w])] > 0.0:
            if not x > L:
                return False
        elif not x < 0.0:
            return False
    for v in range(V.n_vehicles):
        for k in range(np.int64(segment_at(K, b, v, tl)), K.n_seg[b, v]):
            j = ix(k)
            if not K.seg_v[b, v, j] > 0.0 or (K.seg_g[b, v, j] == 0.0 and K.seg_a[b, v, j] < 0.0):
                return False
    return True


@step_kernel
def integrate_tail(y, t, steps_left, dt, S, mon, members, todo, n_members, observe_end, dyn, st):
    """The last ``todo[i]`` steps of ``members[i]`` (i < ``n_members``), whose
    wheels have all left the deck for good: only the bridge's free vibration.

    With no wheel on the deck the modes are uncoupled from the vehicles and
    from each other, so this is the arithmetic of :func:`rk4_step` and
    :func:`~vbi_env.coupling.kernels.rhs` on the modal rows alone, and the
    effects are those of :func:`~vbi_env.coupling.kernels.effect_values` with
    no wheel terms: the effect extremes (and their times) are bit-identical
    to integrating the whole state.  The vehicle rows and the last wheel
    forces keep their values of the hand-over; the wheel-force extremes and
    the lift-off flag count wheels on the deck only, so they are complete."""
    V, Bt, Ef = S.vehicle, S.bridge, S.effect
    nq = V.minv.shape[0]
    nm = Bt.omega.shape[0]
    ne = Ef.modal.shape[0]
    oq, ov = nq, 2 * nq + nm
    h2 = 0.5 * dt
    h6 = dt / 6.0
    yT = y.T                     # (state row, member): the layout modal_effect reads
    for i in range(n_members):
        b = members[i]
        tl = t[b]
        taken = 0
        while True:
            if taken < todo[i] or observe_end:
                for e in range(ne):
                    dyn[e, 0] = modal_effect(yT, oq, b, Ef.modal[e])
                    st[e, 0] = 0.0
                _effect_extremes(mon, b, tl, dyn, st, 0)
            if taken == todo[i]:
                break
            bad = False
            for j in range(nm):
                w2 = Bt.omega[j] ** 2
                c2 = 2.0 * Bt.zeta[j] * Bt.omega[j]
                q = y[b, oq + j]
                v = y[b, ov + j]
                k1q, k1v = v, modal_acceleration(q, v, w2, c2, 0.0)
                q2, v2 = q + h2 * k1q, v + h2 * k1v
                k2q, k2v = v2, modal_acceleration(q2, v2, w2, c2, 0.0)
                q3, v3 = q + h2 * k2q, v + h2 * k2v
                k3q, k3v = v3, modal_acceleration(q3, v3, w2, c2, 0.0)
                q4, v4 = q + dt * k3q, v + dt * k3v
                k4q, k4v = v4, modal_acceleration(q4, v4, w2, c2, 0.0)
                q = q + h6 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
                v = v + h6 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
                y[b, oq + j] = q
                y[b, ov + j] = v
                bad = bad or not (abs(q) < DIVERGENCE_LIMIT and abs(v) < DIVERGENCE_LIMIT)
            tl = tl + dt
            taken += 1
            if bad:
                mon.diverged_at[b] = tl
                break
        t[b] = tl
        steps_left[b] -= taken


@step_kernel
def _load_lane(l, b, y, t, n_steps, steps_left, mon, members, yb, tl, todo, done, healthy):
    """Put member ``b`` into lane ``l`` of a block: its state, time and the steps it takes in this call."""
    members[l] = b
    tl[l] = t[b]
    for i in range(y.shape[1]):
        yb[i, l] = y[b, i]
    healthy[l] = mon.diverged_at[b] != mon.diverged_at[b]          # NaN: healthy
    todo[l] = min(n_steps, steps_left[b]) if healthy[l] else 0
    done[l] = 0


class Lanes(NamedTuple):
    """Per-lane bookkeeping of a block (W lanes)."""

    members: np.ndarray         # (W,) int: member in the lane
    todo: np.ndarray            # (W,) int: steps it takes in this call
    done: np.ndarray            # (W,) int: steps taken
    busy: np.ndarray            # (W,) bool: the lane holds a member not yet handed back
    healthy: np.ndarray         # (W,) bool: not diverged
    active: np.ndarray          # (W,) bool: steps this step
    ending: np.ndarray          # (W,) bool: hands its member back now
    tailing: np.ndarray         # (W,) bool: hands it back for the bridge-only tail
    tl: np.ndarray              # (W,) times (s)
    th: np.ndarray              # (W,) t + dt / 2
    t1: np.ndarray              # (W,) t + dt
    yb: np.ndarray              # (n, W) states


@nb.njit(cache=True, error_model="numpy")
def _make_lanes(n, W):
    return Lanes(np.empty(W, dtype=np.int64), np.zeros(W, dtype=np.int64), np.zeros(W, dtype=np.int64),
                 np.zeros(W, dtype=np.bool_), np.zeros(W, dtype=np.bool_), np.zeros(W, dtype=np.bool_),
                 np.zeros(W, dtype=np.bool_), np.zeros(W, dtype=np.bool_), np.empty(W), np.empty(W), np.empty(W),
                 np.empty((n, W)))


@step_kernel
def _integrate_queue(y, t, n_steps, steps_left, dt, S, K, mon, hist, record, observe_end, queue, wk, ln, lanes,
                     tail_bridge_only, tail_members, tail_todo):
    """Integrate the members ``queue`` (in that order) through one block of W
    lanes (W = the block width of ``wk``; lane bookkeeping in ``ln``,
    :class:`Lanes`).

    A lane whose member has taken its steps hands it back (state, time, steps
    left; observed once more at its final state if ``observe_end``) and takes
    the next member of the queue, so lanes idle only at the queue's tail, not
    while the longest member of a fixed block finishes.  A lane's arithmetic
    depends on its own member only, so neither the lane nor the order changes
    a result.

    If ``tail_bridge_only``, a member whose wheels have all left the deck for
    good is handed back there and its remaining steps integrate the bridge
    alone (:func:`integrate_tail`, after the block; ``tail_members`` and
    ``tail_todo``, one entry per queue member, hold them)."""
    n = y.shape[1]
    W = wk.k1.shape[1]
    n_q = queue.shape[0]
    members, todo, done, busy, healthy = ln.members, ln.todo, ln.done, ln.busy, ln.healthy
    active, ending, tl, th, t1, yb = ln.active, ln.ending, ln.tl, ln.th, ln.t1, ln.yb
    if n_q == 0:
        return
    for l in range(W):                          # idle lanes carry a copy of the first member, never handed back
        _load_lane(l, queue[0], y, t, n_steps, steps_left, mon, members, yb, tl, todo, done, healthy)
    tp0, tph, tp1, sw, s_v, v_v = wk.tp0, wk.tph, wk.tp1, wk.sw, wk.s_v, wk.v_v
    k1, k2, k3, k4, ytmp, dyn, st = wk.k1, wk.k2, wk.k3, wk.k4, wk.ytmp, wk.dyn, wk.st
    force = sw.force_N
    next_q = 0
    n_tail = 0
    tailing = ln.tailing
    while True:
        loaded = False
        for l in range(W):
            if not busy[l] and next_q < n_q:
                _load_lane(l, queue[next_q], y, t, n_steps, steps_left, mon, members, yb, tl, todo, done, healthy)
                busy[l] = True
                next_q += 1
                loaded = True
        if loaded:
            time_part(tl, members, S, K, tp0, s_v, v_v, lanes, True)
        n_ending = 0
        n_busy = 0
        n_final = 0
        for l in range(W):
            ending[l] = busy[l] and done[l] >= todo[l]
            n_final += 1 if ending[l] else 0
            tailing[l] = (tail_bridge_only and busy[l] and healthy[l] and not ending[l]
                          and left_for_good(ix(members[l]), l, tl[l], S, K, tp0))
            ending[l] = ending[l] or tailing[l]
            n_ending += 1 if ending[l] else 0
            n_busy += 1 if busy[l] else 0
        if n_ending > 0:
            if observe_end and n_final > 0:
                for l in range(W):
                    active[l] = ending[l] and healthy[l] and not tailing[l]
                rhs(yb, k1, S, tp0, sw, lanes, True)
                observe_state(tl, yb, members, active, S, K, tp0, force, dyn, st, mon, hist, record, lanes)
            for l in range(W):
                if ending[l]:
                    b = members[l]
                    t[b] = tl[l]
                    steps_left[b] -= done[l]
                    for i in range(n):
                        y[b, i] = yb[i, l]
                    busy[l] = False
                    if tailing[l]:
                        tail_members[n_tail] = b
                        tail_todo[n_tail] = todo[l] - done[l]
                        n_tail += 1
            if next_q < n_q:
                continue                        # refill the freed lanes first
            n_busy -= n_ending
        if n_busy == 0:
            break
        for l in range(W):
            active[l] = busy[l] and done[l] < todo[l]
            th[l] = tl[l] + 0.5 * dt
            t1[l] = tl[l] + dt
        rhs(yb, k1, S, tp0, sw, lanes, True)
        observe_state(tl, yb, members, active, S, K, tp0, force, dyn, st, mon, hist, record, lanes)
        time_part(th, members, S, K, tph, s_v, v_v, lanes, False)
        time_part(t1, members, S, K, tp1, s_v, v_v, lanes, True)
        rk4_step(yb, dt, S, tp0, tph, tp1, sw, k1, k2, k3, k4, ytmp, active, lanes)
        for l in range(W):
            if active[l]:
                tl[l] = t1[l]
                done[l] += 1
                bad = False
                for i in range(n):
                    if not (abs(yb[i, l]) < DIVERGENCE_LIMIT):
                        bad = True
                if bad:
                    mon.diverged_at[members[l]] = tl[l]
                    healthy[l] = False
                    todo[l] = done[l]
        tp0, tp1 = tp1, tp0
    integrate_tail(y, t, steps_left, dt, S, mon, tail_members, tail_todo, n_tail, observe_end, dyn, st)


@nb.njit(cache=True, error_model="numpy")
def _advance_queue(y, t, n_steps, steps_left, dt, vehicle, bridge, effect, options, K, mon, hist, record,
                   observe_end, lanes, width, queue, tail_bridge_only):
    """The members ``queue`` through one block of ``width`` lanes, on the calling thread."""
    S = Tables(vehicle, bridge, effect, options)
    n = y.shape[1]
    n_q = queue.shape[0]
    wk = _block_work(S, n, effect.modal.shape[0], width)
    _integrate_queue(y, t, n_steps, steps_left, dt, S, K, mon, hist, record, observe_end, queue, wk,
                     _make_lanes(n, width), lanes, tail_bridge_only, np.empty(n_q, np.int64), np.empty(n_q, np.int64))


@nb.njit(parallel=True, cache=True, error_model="numpy")
def _advance(y, t, n_steps, steps_left, dt, vehicle, bridge, effect, options, K, mon, hist, record, observe_end,
             lanes, width, queue, queue_start, tail_bridge_only):
    # the table groups come in flat: numba's parallel loop cannot take a
    # tuple of tuples of arrays as an argument, so the queue regroups them
    for k in nb.prange(queue_start.shape[0] - 1):
        _advance_queue(y, t, n_steps, steps_left, dt, vehicle, bridge, effect, options, K, mon, hist, record,
                       observe_end, lanes, width, queue[queue_start[k]:queue_start[k + 1]], tail_bridge_only)


def block_width(batch: int, threads: int) -> int:
    """Members per block: every core gets a block, blocks hold at most
    :data:`~vbi_env.coupling.kernels.LANES` members; a lone member runs the
    scalar kernels."""
    if batch <= 1:
        return 1
    return int(max(2, min(LANES, -(-batch // max(threads, 1)))))


def worker_queues(steps: np.ndarray, workers: int) -> tuple[np.ndarray, np.ndarray]:
    """Members of a batch dealt to ``workers`` queues, the longest first to the
    least loaded queue (LPT scheduling on the steps each member takes, ``steps``
    (B,)), each queue longest first; returns ``(queue, queue_start)``: queue k is
    ``queue[queue_start[k]:queue_start[k + 1]]``."""
    steps = np.asarray(steps, np.int64)
    order = np.argsort(-steps, kind="stable")
    if workers == 1:
        return order.astype(np.int64), np.array([0, steps.shape[0]], np.int64)
    owner = _lpt_owners(steps[order], int(workers))
    by_worker = np.argsort(owner, kind="stable")                  # keeps longest-first within a queue
    queue = order[by_worker].astype(np.int64)
    queue_start = np.concatenate([[0], np.cumsum(np.bincount(owner, minlength=workers))]).astype(np.int64)
    return queue, queue_start


@nb.njit(cache=True)
def _lpt_owners(sorted_steps, workers):
    """Queue of each member, members taken longest first (``sorted_steps``),
    each to the least loaded queue (the first of equals); a member of no steps
    counts 1.  Compiled: the closed-loop env deals its members at every
    control interval."""
    load = np.zeros(workers, np.int64)
    owner = np.empty(sorted_steps.shape[0], np.int64)
    for i in range(sorted_steps.shape[0]):
        k = 0
        for j in range(1, workers):
            if load[j] < load[k]:
                k = j
        owner[i] = k
        load[k] += max(sorted_steps[i], 1)
    return owner


class Outputs(NamedTuple):
    """What :func:`advance` records into, whichever backend runs it."""

    history: History            # the caller's, or an empty one (capacity 0) that records nothing
    record: bool                # the caller asked for a history
    tail_bridge_only: bool      # the bridge-only tail is taken (never while recording)


def advance_outputs(system, y: np.ndarray, history: History | None, tail_bridge_only: bool) -> Outputs:
    """The :class:`Outputs` of an :func:`advance` call on the states ``y`` (B, n_state)."""
    if history is None:
        return Outputs(History.empty(y.shape[0], 0, y.shape[1], system.n_wheels, len(system.effects)), False,
                       bool(tail_bridge_only))
    return Outputs(history, True, False)


#: The backends of :func:`advance`: the CPU kernels and the CUDA kernel (:mod:`vbi_env.solver.cuda`).
BACKENDS = ("cpu", "cuda")


def check_backend(backend, available: bool = False) -> str:
    """``backend`` if it names one of :data:`BACKENDS`, else a one-line
    :class:`~vbi_env.errors.ScenarioError` (a ``ValueError``); with
    ``available``, also check that it can run here (for ``"cuda"``:
    numba-cuda installed and a device visible), so a long study fails before
    its first batch rather than at it."""
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ScenarioError(f"backend = {backend!r}: expected one of {', '.join(map(repr, BACKENDS))}")
    if available and backend == "cuda":
        from .cuda import require_cuda

        require_cuda()
    return backend


def advance(system, y: np.ndarray, t: np.ndarray, n_steps: int, steps_left: np.ndarray, monitor: Monitor,
            history: History | None = None, observe_end: bool = False, tail_bridge_only: bool = False,
            backend: str = "cpu") -> None:
    """Advance every member of ``system`` by up to ``n_steps`` RK4 steps in place.

    Parameters
    ----------
    y : ndarray, shape (B, n_state)
        States (:class:`~vbi_env.coupling.system.StateLayout`), updated in place.
    t : ndarray, shape (B,)
        Times (s), updated in place.
    n_steps : int
        Steps to take at most in this call.
    steps_left : ndarray of int, shape (B,)
        Steps each member still has to go; members stop at 0 (decremented in place).
    monitor, history
        Running outputs (:class:`Monitor`, optional :class:`History`), updated in place.
    observe_end : bool
        Also evaluate the outputs at the final state (use it on the last call).
    tail_bridge_only : bool
        Once every wheel of a member has left the deck for good, integrate only
        the bridge's free vibration (its 2 N modal rows instead of the whole
        state).  Every output of ``monitor`` is the same (bit for bit) except
        ``last_force``, and the vehicle rows of ``y`` stay at their values of
        that moment.  Not with a ``history``.
    backend : {"cpu", "cuda"}
        Where to integrate: the CPU kernels (both cores) or a CUDA device,
        one thread per member (:func:`vbi_env.solver.cuda.advance_cuda`:
        the same outputs, needs the extra ``cuda`` and a device).
    """
    if check_backend(backend) == "cuda":
        from .cuda import advance_cuda

        advance_cuda(system, y, t, n_steps, steps_left, monitor, history, observe_end, tail_bridge_only)
        return
    kernel, args = planned_call(advance_plan(system, y, monitor, history, observe_end, tail_bridge_only),
                                y, t, n_steps, steps_left)
    kernel(*args)


class AdvancePlan(NamedTuple):
    """What :func:`advance` on the CPU passes its compiled kernel apart from the
    states, times and steps of a call: fixed for a batch, its monitor and history."""

    kernel: object              # _advance_queue (one queue) or _advance (one per core)
    fixed_args: tuple           # dt, tables, kinematics, outputs, lanes and block width
    n_queues: int
    tail: bool


def advance_plan(system, y: np.ndarray, monitor: Monitor, history: History | None = None,
                 observe_end: bool = False, tail_bridge_only: bool = False) -> AdvancePlan:
    """The :class:`AdvancePlan` of :func:`advance` calls on the states ``y``
    (B, n_state) with these outputs, for a caller that advances the same
    batch again and again (the closed-loop envs, every control interval)."""
    history, record, tail = advance_outputs(system, y, history, tail_bridge_only)
    S = system.tables
    B = y.shape[0]
    threads = 1 if B == 1 else nb.get_num_threads()     # a lone member never starts the thread pool
    width = block_width(B, threads)
    # one queue per core, balanced on the steps to take; a block's lanes refill from its queue
    n_queues = min(threads, -(-B // width))
    fixed = (float(system.dt_s), S.vehicle, S.bridge, S.effect, S.options, system.kin, monitor.arrays(),
             history.arrays(), record, observe_end, lanes_of(1 if width == 1 else 2), width)
    # one block (a lone member): no thread pool to start or wait for
    return AdvancePlan(_advance_queue if n_queues == 1 else _advance, fixed, n_queues, tail)


def planned_call(plan: AdvancePlan, y: np.ndarray, t: np.ndarray, n_steps: int, steps_left: np.ndarray):
    """``(kernel, args)`` such that ``kernel(*args)`` advances ``y`` by ``plan``."""
    queue, queue_start = worker_queues(np.minimum(steps_left, int(n_steps)), plan.n_queues)
    head = (y, t, int(n_steps), steps_left, *plan.fixed_args)
    if plan.n_queues == 1:
        return plan.kernel, (*head, queue, plan.tail)
    return plan.kernel, (*head, queue, queue_start, plan.tail)

