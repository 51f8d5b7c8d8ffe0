"""The GPU backend: one CUDA thread per crossing (numba-cuda).

Each thread integrates one batch member through all its steps inside one
kernel launch: :func:`crossing_thread` is the whole per-member loop of the
CPU path (:func:`~vbi_env.solver.fixed_step.rk4_step` with the Coulomb
friction step, the running extremes of
:func:`~vbi_env.solver.fixed_step.observe_state`, the bridge-only tail of
:func:`~vbi_env.solver.fixed_step.integrate_tail`), calling the *same*
compiled physics functions as the CPU kernels on the member's own column of
the work arrays.  There is no second copy of the physics to keep in step:
numba compiles those functions for the GPU from the same source.

Layout.  The work arrays carry the threads on their last axis (the lane axis
of the CPU kernels, :mod:`vbi_env.coupling.kernels`), so the 32 threads of a
warp read neighbouring addresses (coalesced); a thread's state, time parts
and scratch are the column ``[..., i:i + 1]``, which the physics functions
see as a lone member (``lanes = (0,)``).  Tables are read-only in global
memory.  Members are sorted longest first, so a warp's threads finish
together.

Arithmetic.  float64 throughout, no fast-math, and multiply-adds are not
contracted into fused multiply-adds (NVVM contracts them by default), so a
member's result equals the CPU kernel's to the last bit except where the
GPU's ``expm1`` (speed profiles with a constant-grade segment) differs from
the CPU's in its last digit.

Without a GPU, the kernel runs under numba-cuda's simulator
(``NUMBA_ENABLE_CUDASIM=1``): every thread then runs
:func:`crossing_thread` as compiled for the CPU, which the tests compare
with the CPU backend; a second test compiles the kernel to PTX.
"""
from __future__ import annotations

import contextlib
from typing import NamedTuple

import numba as nb
import numpy as np

from ..coupling.kernels import StageWork, TimePart, make_stage_work, make_time_part, rhs, time_part
from ..errors import ScenarioError
from .fixed_step import (DIVERGENCE_LIMIT, History, Monitor, advance_outputs, integrate_tail, left_for_good,
                         observe_state, rk4_step)

#: Threads per CUDA block (a multiple of the warp's 32).  A thread's arrays
#: live in the work arrays (global memory, interleaved by thread as local
#: memory would be) and its scalars in registers; the kernel is large and
#: register-hungry, so small blocks leave room for several per multiprocessor.
THREADS_PER_BLOCK = 64


class CudaUnavailableError(ScenarioError):
    """``backend="cuda"`` was asked for where no CUDA device is visible
    (without numba-cuda it is :class:`~vbi_env.extras.MissingExtraError`)."""


class ThreadWork(NamedTuple):
    """Work arrays of a launch, threads on the last axis (B = threads).

    The time parts and stage scratch are those of the CPU kernels
    (:class:`~vbi_env.coupling.kernels.TimePart`,
    :class:`~vbi_env.coupling.kernels.StageWork`) with B lanes; their
    per-block fields (``any_on``, ``g``, ``g_sum``, ``wheels_on``) get a
    trailing thread axis."""

    tp0: TimePart
    tph: TimePart
    tp1: TimePart
    sw: StageWork
    yb: np.ndarray              # (n, B) states being integrated
    k1: np.ndarray              # (n, B) RK4 stage slopes
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    ytmp: np.ndarray            # (n, B) stage states
    dyn: np.ndarray             # (E, B) effect values
    st: np.ndarray              # (E, B)
    s_v: np.ndarray             # (nv, B) vehicle travels
    v_v: np.ndarray             # (nv, B) and speeds
    members: np.ndarray         # (B,) int: member of each thread
    tl: np.ndarray              # (B,) times (s)
    th: np.ndarray              # (B,) t + dt / 2
    t1: np.ndarray              # (B,) t + dt
    active: np.ndarray          # (B,) bool
    tail_todo: np.ndarray       # (B,) int: steps handed to the bridge-only tail


class Run(NamedTuple):
    """The batch's run arrays (as :func:`~vbi_env.solver.fixed_step.advance`
    takes them) and the thread order."""

    y: np.ndarray               # (B, n) states, updated in place
    t: np.ndarray               # (B,) times (s)
    steps_left: np.ndarray      # (B,) int
    order: np.ndarray           # (B,) int: member of thread i, longest first


def _time_parts(S, threads: int) -> TimePart:
    nw = S.vehicle.wheel_xi.shape[0]
    tp = make_time_part(S, threads)
    return tp._replace(any_on=np.zeros((nw, threads), np.int64))


def _stage_work(S, threads: int) -> StageWork:
    nw = S.vehicle.wheel_xi.shape[0]
    nr = S.bridge.psi.shape[2]
    sw = make_stage_work(S, threads)
    return sw._replace(g=np.zeros((nr, threads)), g_sum=np.zeros((nr, threads)),
                       wheels_on=np.zeros((nw, threads), np.int64))


def thread_work(S, n_state: int, n_effects: int, threads: int) -> ThreadWork:
    """Host work arrays of a launch of ``threads`` threads."""
    nv = S.vehicle.n_vehicles
    e = max(n_effects, 1)
    col = lambda rows: np.zeros((rows, threads))  # noqa: E731
    return ThreadWork(_time_parts(S, threads), _time_parts(S, threads), _time_parts(S, threads),
                      _stage_work(S, threads), col(n_state), col(n_state), col(n_state), col(n_state),
                      col(n_state), col(n_state), col(e), col(e), col(nv), col(nv),
                      np.zeros(threads, np.int64), np.zeros(threads), np.zeros(threads), np.zeros(threads),
                      np.zeros(threads, np.bool_), np.zeros(threads, np.int64))


@nb.njit(cache=True, inline="always")
def _time_part_column(tp, i):
    """Thread ``i``'s column of the time parts, as a lone member's."""
    return TimePart(tp.x_m[:, i:i + 1], tp.xdot_mps[:, i:i + 1], tp.on[:, i:i + 1], tp.phi[:, :, i:i + 1],
                    tp.dphi[:, :, i:i + 1], tp.psi[:, i:i + 1, :], tp.cell[:, i:i + 1], tp.frac[:, i:i + 1],
                    tp.line[i:i + 1], tp.road_m[:, i:i + 1], tp.road_rate_mps[:, i:i + 1],
                    tp.accel_mps2[:, i:i + 1], tp.any_on[:, i])


@nb.njit(cache=True, inline="always")
def _stage_work_column(sw, i):
    """Thread ``i``'s column of the stage scratch, as a lone member's."""
    return StageWork(sw.force_N[:, i:i + 1], sw.force0_N[:, i:i + 1], sw.g[:, i], sw.g_sum[:, i],
                     sw.ures_m[:, i:i + 1], sw.scratch[:, i:i + 1], sw.wheels_on[:, i], sw.gen[:, i:i + 1],
                     sw.spring_N[:, i:i + 1], sw.spring_rate[:, i:i + 1], sw.friction_N[:, i:i + 1],
                     sw.free_rate[:, i:i + 1], sw.stuck_N[:, i:i + 1], sw.fixed[:, i:i + 1], sw.pgs[:, i:i + 1])


@nb.njit(cache=True, error_model="numpy")
def crossing_thread(i, n_steps, dt, observe_end, tail_bridge_only, record, S, K, run, wk, mon, hist):
    """Thread ``i``: up to ``n_steps`` RK4 steps of member ``run.order[i]``.

    The per-member loop of
    :func:`~vbi_env.solver.fixed_step._integrate_queue` for one lane: load
    the member, step while it has steps to take (observing each state before
    the step), hand it to the bridge-only tail once its wheels have left the
    deck for good (if ``tail_bridge_only``), stop a diverged member, observe
    the final state (if ``observe_end``) and store the member back."""
    lanes = (0,)
    b = run.order[i]
    y, t, steps_left = run.y, run.t, run.steps_left
    n = y.shape[1]
    yb, k1, k2, k3, k4, ytmp = (wk.yb[:, i:i + 1], wk.k1[:, i:i + 1], wk.k2[:, i:i + 1], wk.k3[:, i:i + 1],
                                wk.k4[:, i:i + 1], wk.ytmp[:, i:i + 1])
    dyn, st, s_v, v_v = wk.dyn[:, i:i + 1], wk.st[:, i:i + 1], wk.s_v[:, i:i + 1], wk.v_v[:, i:i + 1]
    members, tl, th, t1, active = (wk.members[i:i + 1], wk.tl[i:i + 1], wk.th[i:i + 1], wk.t1[i:i + 1],
                                   wk.active[i:i + 1])
    tp0, tph, tp1 = _time_part_column(wk.tp0, i), _time_part_column(wk.tph, i), _time_part_column(wk.tp1, i)
    sw = _stage_work_column(wk.sw, i)
    force = sw.force_N
    members[0] = b
    tl[0] = t[b]
    for k in range(n):
        yb[k, 0] = y[b, k]
    healthy = mon.diverged_at[b] != mon.diverged_at[b]            # NaN: healthy
    todo = min(n_steps, steps_left[b]) if healthy else 0
    done = 0
    tailing = False
    time_part(tl, members, S, K, tp0, s_v, v_v, lanes, True)
    while done < todo:
        if tail_bridge_only and left_for_good(b, 0, tl[0], S, K, tp0):
            tailing = True
            break
        active[0] = True
        th[0] = tl[0] + 0.5 * dt
        t1[0] = tl[0] + dt
        rhs(yb, k1, S, tp0, sw, lanes, True)
        observe_state(tl, yb, members, active, S, K, tp0, force, dyn, st, mon, hist, record, lanes)
        time_part(th, members, S, K, tph, s_v, v_v, lanes, False)
        time_part(t1, members, S, K, tp1, s_v, v_v, lanes, True)
        rk4_step(yb, dt, S, tp0, tph, tp1, sw, k1, k2, k3, k4, ytmp, active, lanes)
        tl[0] = t1[0]
        done += 1
        bad = False
        for k in range(n):
            if not (abs(yb[k, 0]) < DIVERGENCE_LIMIT):
                bad = True
        if bad:
            mon.diverged_at[b] = tl[0]
            healthy = False
            break
        tp0, tp1 = tp1, tp0
    if observe_end and healthy and not tailing:
        active[0] = True
        rhs(yb, k1, S, tp0, sw, lanes, True)
        observe_state(tl, yb, members, active, S, K, tp0, force, dyn, st, mon, hist, record, lanes)
    t[b] = tl[0]
    steps_left[b] -= done
    for k in range(n):
        y[b, k] = yb[k, 0]
    if tailing:
        tail_todo = wk.tail_todo[i:i + 1]
        tail_todo[0] = todo - done
        integrate_tail(y, t, steps_left, dt, S, mon, members, tail_todo, 1, observe_end, dyn, st)


def require_cuda():
    """numba's CUDA module, or one clear error: numba-cuda missing
    (:class:`~vbi_env.extras.MissingExtraError`) or no device visible
    (:class:`CudaUnavailableError`)."""
    from ..extras import require

    require("cuda", "numba_cuda", 'backend="cuda"')
    from numba import cuda

    if not cuda.is_available():
        raise CudaUnavailableError('backend="cuda": no CUDA device is visible (numba.cuda.is_available() is '
                                   'False); use backend="cpu"')
    return cuda


def _simulated() -> bool:
    from numba import config

    return bool(config.ENABLE_CUDASIM)


@contextlib.contextmanager
def exact_multiply_add():
    """Compile CUDA code inside this block without fused multiply-adds.

    NVVM contracts ``a * b + c`` into one FMA (one rounding instead of two)
    unless it is given ``-fma=0``, and numba-cuda has no switch for it; the
    CPU kernels round twice.  While the block runs, numba-cuda's NVVM
    compile step is handed ``fma=False`` (kernels compile on first launch,
    so launches go inside the block)."""
    from numba.cuda.cudadrv import nvvm

    compile_ir = nvvm.compile_ir

    def without_fma(llvmir, **options):
        options.setdefault("fma", False)
        return compile_ir(llvmir, **options)

    nvvm.compile_ir = without_fma
    try:
        yield
    finally:
        nvvm.compile_ir = compile_ir


def _device_copy(tree, cuda, stream):
    """``tree`` (arrays and named tuples of them) on the device; the
    simulator runs on host memory, so there it is ``tree`` itself."""
    if _simulated():
        return tree
    if isinstance(tree, np.ndarray):
        return cuda.to_device(np.ascontiguousarray(tree), stream=stream)
    if isinstance(tree, tuple):
        return type(tree)(*(_device_copy(v, cuda, stream) for v in tree))
    return tree


def _host_copy(device_tree, host_tree, stream) -> None:
    """Copy the arrays of ``device_tree`` back into ``host_tree``'s in place."""
    if device_tree is host_tree:
        return
    if isinstance(host_tree, np.ndarray):
        if host_tree.flags.c_contiguous:
            device_tree.copy_to_host(host_tree, stream=stream)
        else:
            host_tree[...] = device_tree.copy_to_host(stream=stream)
    elif isinstance(host_tree, tuple):
        for d, h in zip(device_tree, host_tree):
            _host_copy(d, h, stream)


def tree_bytes(tree) -> int:
    """Bytes of the arrays in ``tree`` (arrays and named tuples of them)."""
    if isinstance(tree, np.ndarray):
        return int(tree.nbytes)
    if isinstance(tree, tuple):
        return sum(tree_bytes(v) for v in tree)
    return 0


def _check_device_memory(cuda, needed_bytes: int, batch: int) -> None:
    if _simulated():
        return
    free_bytes = int(cuda.current_context().get_memory_info().free)
    if needed_bytes > 0.9 * free_bytes:
        raise ScenarioError(f"backend=\"cuda\": a batch of {batch} crossings needs {needed_bytes / 2**30:.1f} GiB of "
                            f"device memory, {free_bytes / 2**30:.1f} GiB are free; simulate it in smaller batches "
                            "(--chunk), or with fewer distinct roads per batch (each road row is sampled per member)")


def advance_cuda(system, y: np.ndarray, t: np.ndarray, n_steps: int, steps_left: np.ndarray, monitor: Monitor,
                 history: History | None = None, observe_end: bool = False, tail_bridge_only: bool = False,
                 threads_per_block: int = THREADS_PER_BLOCK) -> None:
    """:func:`~vbi_env.solver.fixed_step.advance` on a CUDA device: the same
    arguments, updated in place with the same values.

    Raises
    ------
    MissingExtraError
        numba-cuda is not installed (the extra ``cuda``).
    CudaUnavailableError
        No CUDA device is visible.
    """
    cuda = require_cuda()
    from .cuda_kernel import crossing_kernel as kernel

    B = y.shape[0]
    if B == 0:
        return
    history, record, tail = advance_outputs(system, y, history, tail_bridge_only)
    S = system.tables
    order = np.argsort(-np.minimum(steps_left, int(n_steps)), kind="stable").astype(np.int64)
    run = Run(y, t, steps_left, order)
    work = thread_work(S, y.shape[1], len(system.effects), B)
    mon, hist = monitor.arrays(), history.arrays()
    _check_device_memory(cuda, sum(tree_bytes(x) for x in (S, system.kin, run, work, mon, hist)), B)
    stream = None if _simulated() else cuda.stream()
    d_S, d_K, d_run, d_work, d_mon, d_hist = (_device_copy(x, cuda, stream)
                                              for x in (S, system.kin, run, work, mon, hist))
    blocks = -(-B // int(threads_per_block))
    args = (B, int(n_steps), float(system.dt_s), bool(observe_end), tail, record, d_S, d_K, d_run, d_work, d_mon,
            d_hist)
    with exact_multiply_add():
        if stream is None:
            kernel[blocks, int(threads_per_block)](*args)
        else:
            kernel[blocks, int(threads_per_block), stream](*args)
    for d, h in ((d_run, run), (d_mon, mon), (d_hist, hist)):
        _host_copy(d, h, stream)
    if stream is not None:
        stream.synchronize()
