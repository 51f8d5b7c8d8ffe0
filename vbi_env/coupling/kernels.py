"""Per-step physics of the coupled vehicle-bridge system, batch-first (numba).

Every function here works on a *block* of ``LANES`` batch members at once:
arrays carry the members on their last, contiguous axis (structure of
arrays), so the arithmetic of the inner ``for l in range(LANES)`` loops is
the same for every lane and LLVM vectorises it across crossings (SIMD).
Wheels on or off the deck are masks (``on = 0 / 1``), not branches.

For a block at times ``t[l]`` and states ``y[:, l]`` (``y = [q_veh, q_bridge,
q_veh', q_bridge']``, :class:`~vbi_env.coupling.system.StateLayout`):

1. :func:`time_part` - everything that depends on the time only (the travel
   is prescribed): wheel positions ``x_w = x_entry + dir (s + xi_w)``, mode
   shapes and slopes at the wheels, the low-rank residual shapes ``psi``,
   the road ``r``, ``r'``, each vehicle's acceleration;
2. :func:`wheel_forces` - ``F = P + k_t d + c_t d'`` with ``d = r - u - z_w``
   and the quasi-static residual deflection ``u_res = sum_m psi_m g_m``,
   ``g_m = s_m sum_w psi_m(x_w) F_w``: the wheel-wheel residual flexibility
   in low-rank form ``R ~ Psi S Psi^T`` (cost linear in the wheels), the
   algebraic loop solved by ``n_iter`` fixed-point sweeps, ``F = max(F, 0)``
   for unilateral contact;
3. :func:`rhs` - vehicle accelerations ``M q'' = -B_s^T f_s + B_w^T (F - P)
   + g_long a`` (the suspension friction of :func:`element_friction`, the
   d'Alembert forces of longitudinal acceleration) and modal accelerations
   ``q_j'' = -2 zeta w q_j' - w^2 q_j + sum_w on_w F_w Phi_j / M_j``;
   with the unregularised Coulomb law, :func:`coulomb_friction` finds the
   friction forces once per step from its first stage;
4. :func:`effect_values` - ``E = sum_j q_j E_j + sum_w on_w F_w R_E(x_w)`` and
   the crawl ``E_st = sum_w on_w P_w I_E(x_w)`` with the *exact* residual
   influence lines of the effects (docs: Theory, Residual flexibility).

The tyre dashpot sees the total rate of the compression along the moving
contact, ``d' = v r'(x) - (sum_j q_j' Phi_j + v q_j dPhi_j/dx) - z_w'``; the
rate of the (small, quasi-static) residual deflection is left out of ``d'``
- its effect is inside the 3-modes-plus-correction vs 40-modes check of the
verification suite.

Tables are sampled on uniform grids per wheel line (a line = one lateral
position ``y``) and linearly interpolated, so no mesh is searched in a step.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.core.compiler import Compiler

#: LLVM fast-math flags of the kernels: none.  Without contraction (FMA) and
#: reassociation, scalar and SIMD code round identically, so a member's result
#: is bit-identical whatever its block width and its batch neighbours.
FAST = False

#: Most batch members per block (the lane loops run over the members of a
#: block; 16 measured best on the 2-core AVX2/AVX-512 machine: 8 gave 25 %
#: more cost per member, 32 and 64 no less).  The kernels take a tuple
#: ``lanes`` (:func:`lanes_of`) whose length tells a lone member (1: the lane
#: loops vanish at compile time) from a block (its width read at run time).
LANES = 16


def lanes_of(width: int) -> tuple:
    """The ``lanes`` argument of the kernels for a block of ``width`` members."""
    return (0,) * int(width)


@nb.njit(cache=True, inline="always")
def lane_count(lanes, n):
    """Lanes of a block: the constant 1 for a lone member (its lane loops
    vanish), else ``n`` at run time (LLVM vectorises runtime-count loops
    with alias checks better than fully unrolled constant-count ones)."""
    if len(lanes) == 1:
        return 1
    return n


class NoAliasPipeline(Compiler):
    """numba's default compiler pipeline with its ``noalias`` flag set: every
    array argument of the function is an LLVM ``noalias`` pointer (no array the
    function writes is reached through another argument).  LLVM then drops the
    run-time overlap checks of the short lane loops and keeps loaded values in
    registers across stores.  The flag changes no arithmetic: results are
    bit-identical with and without it.  The promise is the caller's: a kernel
    must never get an array it writes together with a view of that array as
    another argument (the results would silently go stale)."""

    def define_pipelines(self):
        self.state.flags.noalias = True
        return super().define_pipelines()


#: Decorator of the per-step kernels (called several times per step and
#: member), compiled
#:
#: * without numba's reference counting: with it, every call of a function
#:   taking the table tuples increfs and decrefs each of their ~80 arrays
#:   (atomic operations, ~2 us per right-hand side of a lone member, the
#:   largest cost of a lone step).  The kernels only index arrays their callers
#:   own and allocate none, so the counts have nothing to protect;
#: * with ``noalias`` arguments (:class:`NoAliasPipeline`): the arrays a kernel
#:   writes (state slopes, time parts, scratch, monitor, lanes) are distinct
#:   allocations, never views of another argument of the same call.
step_kernel = nb.njit(cache=True, _nrt=False, error_model="numpy", fastmath=FAST, pipeline_class=NoAliasPipeline)

_LN2 = 0.6931471805599453
_INV_LN2 = 1.4426950408889634
_TANH_SATURATION = 20.0     # tanh(20) = 1 - 8.5e-18: 1 to double precision
#: 1 / (k + 1)!, k = 0..12: exp(s) - 1 = s sum_k s^k / (k + 1)!
_EXP_C = tuple(1.0 / math.factorial(k + 1) for k in range(13))


# ------------------------------------------------------------ friction law
@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _expm1_neg(y):
    """``exp(-y) - 1`` for ``0 <= y <= 40`` in plain arithmetic (vectorisable:
    numba's ``math.exp`` is a scalar libm call without SVML).

    ``y = n ln2 - s`` with ``|s| <= ln2 / 2``; ``exp(s) - 1 = s P(s)`` by its
    Taylor series to degree 13 (truncation < 2e-17 relative), ``P`` evaluated
    by Estrin's scheme: the powers ``s^2, s^4, s^8`` and independent pairs, a
    dependency chain of ~8 operations instead of Horner's 26 (the friction law
    runs it for every suspension element at every stage, and the lane loops
    are too short for out-of-order execution to hide a long chain);
    ``2^-n`` from the bits of n.
    """
    n = int(y * _INV_LN2 + 0.5)
    s = n * _LN2 - y
    c = _EXP_C
    s2 = s * s
    s4 = s2 * s2
    s8 = s4 * s4
    p01 = (c[0] + c[1] * s) + (c[2] + c[3] * s) * s2
    p23 = (c[4] + c[5] * s) + (c[6] + c[7] * s) * s2
    p45 = (c[8] + c[9] * s) + (c[10] + c[11] * s) * s2
    q = s * ((p01 + p23 * s4) + (p45 + c[12] * s4) * s8)
    two = 1.0                               # 2^-n, n in [0, 63]
    two *= 0.5 if (n & 1) else 1.0
    two *= 0.25 if (n & 2) else 1.0
    two *= 0.0625 if (n & 4) else 1.0
    two *= 0.00390625 if (n & 8) else 1.0
    two *= 1.52587890625e-05 if (n & 16) else 1.0
    two *= 2.3283064365386963e-10 if (n & 32) else 1.0
    return two * q + (two - 1.0)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def tanh(x):
    """``tanh(x)`` to about 1 ulp in plain arithmetic (vectorisable)."""
    y = min(2.0 * abs(x), 2.0 * _TANH_SATURATION)
    em1 = _expm1_neg(y)                     # exp(-2|x|) - 1, no cancellation
    t = -em1 / (2.0 + em1)
    return t if x >= 0.0 else -t


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def friction_force(rate_mps, f_pull_N, f_comp_N, v_reg_mps):
    """Regularised Coulomb friction (tension positive) of a suspension element.

    ``f = F_pull max(tanh(v / v_reg), 0) + F_comp min(tanh(v / v_reg), 0)``:
    the force opposes the extension rate ``v`` with level ``F_pull`` in
    extension and ``F_comp`` in compression, so ``f v >= 0`` (it always
    dissipates).  ``v_reg <= 0`` switches friction off.
    """
    if v_reg_mps <= 0.0:
        return 0.0
    s = tanh(rate_mps / v_reg_mps)
    return f_pull_N * max(s, 0.0) + f_comp_N * min(s, 0.0)


#: Suspension friction laws (``SolverOptions.friction_law``): none (linear
#: suspension), the regularised ``tanh`` law of :func:`friction_force`, and
#: unregularised Coulomb friction found implicitly once per step
#: (:func:`coulomb_friction`).
FRICTION_NONE = 0
FRICTION_SMOOTH = 1
FRICTION_COULOMB = 2
FRICTION_LAWS = {"none": FRICTION_NONE, "smooth": FRICTION_SMOOTH, "coulomb": FRICTION_COULOMB}

#: Projected Gauss-Seidel of the Coulomb friction: a lane stops sweeping once
#: no element's force moved by more than this fraction of its friction level
#: in a sweep, and after :data:`COULOMB_MAX_SWEEPS` sweeps at most.  A sweep
#: shrinks the error of the sticking elements' forces by about half on the
#: trucks (the spectral radius of Gauss-Seidel on their ``W`` with every
#: element stuck is 0.50); sliding elements settle at their level at once.
#: At 1e-7 of a 4 kN level (0.4 mN) the effects are within 1e-9 of the exact
#: solve's; 1e-9 took 20 % more sweeps on the plate bench.
COULOMB_TOLERANCE = 1e-7
COULOMB_MAX_SWEEPS = 60
#: Over-relaxation of the sweeps (projected SOR), switched on from the first
#: sweep whose largest move exceeds :data:`COULOMB_SLOW_RATIO` of the
#: previous sweep's.  With most elements sliding, plain Gauss-Seidel settles
#: in a few sweeps, where a fixed factor would slow it (its rate is then
#: ``omega - 1``); with every element stuck, Gauss-Seidel's spectral radius
#: 0.50 puts the best factor at ``2 / (1 + sqrt(1 - 0.50)) = 1.17``.  1.2
#: measured on the two trucks' ``W`` with every element stuck: 17 sweeps
#: instead of 28 (a fixed 1.3 takes 20, 1.5 more than Gauss-Seidel); with
#: the sweeps alone (no stuck solve) to a tolerance of 1e-9, per step 8.3
#: instead of 13.7 on the two-truck beam (smooth road, mostly stuck) and 6.9
#: instead of 7.1 on the plate bench (rough road), every effect's maximum the
#: same to 3e-11.  Any factor in (0, 2) converges to the same unique solution.
COULOMB_RELAXATION = 1.2
COULOMB_SLOW_RATIO = 0.3


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def element_friction(law, rate_mps, f_pull_N, f_comp_N, v_reg_mps, held_N):
    """Friction force (N, tension positive) of one suspension element under
    the law ``law`` (:data:`FRICTION_LAWS`): 0 for none, the ``tanh`` law of
    the extension rate ``rate_mps`` for smooth, and the force ``held_N`` that
    :func:`coulomb_friction` found for the step for Coulomb."""
    if law == FRICTION_SMOOTH:
        return friction_force(rate_mps, f_pull_N, f_comp_N, v_reg_mps)
    if law == FRICTION_COULOMB:
        return held_N
    return 0.0


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


#: Rows of the sweeps' per-lane scratch (``StageWork.pgs``, (PGS_ROWS, W)):
#: relaxation factor, last sweep's and this sweep's largest move, still
#: sweeping (1 / 0), sweeps taken, and four partial sums of ``(W f)_e``.
PGS_RELAX, PGS_LAST, PGS_MOVED, PGS_ACTIVE, PGS_SWEEPS, PGS_SUM = range(6)
PGS_ROWS = PGS_SUM + 4


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _row_times_forces(w, e, lo, hi, f, pgs, W):
    """``(W f)_e = sum_j w[e, j] f[j]`` over ``lo <= j < hi`` for every lane,
    into ``pgs[PGS_SUM]``: four partial sums (j = lo + 4i + r into sum r, the
    last columns into sum 0) added pairwise, so a lone member's sum is four
    short chains of additions instead of one long one (the sweeps are
    latency-bound there)."""
    if W == 1:
        # a lone member sums in registers (partial sums kept in the arrays would
        # chain through memory); same terms in the same order as a block's
        s0 = s1 = s2 = s3 = 0.0
        j = lo
        while j + 3 < hi:
            s0 += w[e, j] * f[j, 0]
            s1 += w[e, j + 1] * f[j + 1, 0]
            s2 += w[e, j + 2] * f[j + 2, 0]
            s3 += w[e, j + 3] * f[j + 3, 0]
            j += 4
        while j < hi:
            s0 += w[e, j] * f[j, 0]
            j += 1
        pgs[PGS_SUM, 0] = (s0 + s1) + (s2 + s3)
        return
    a0, a1, a2, a3 = pgs[PGS_SUM], pgs[PGS_SUM + 1], pgs[PGS_SUM + 2], pgs[PGS_SUM + 3]
    for l in range(W):
        a0[l] = 0.0
        a1[l] = 0.0
        a2[l] = 0.0
        a3[l] = 0.0
    j = lo
    while j + 3 < hi:
        w0, w1, w2, w3 = w[e, j], w[e, j + 1], w[e, j + 2], w[e, j + 3]
        f0, f1, f2, f3 = f[j], f[j + 1], f[j + 2], f[j + 3]
        for l in range(W):
            a0[l] += w0 * f0[l]
            a1[l] += w1 * f1[l]
            a2[l] += w2 * f2[l]
            a3[l] += w3 * f3[l]
        j += 4
    while j < hi:
        wj, fj = w[e, j], f[j]
        for l in range(W):
            a0[l] += wj * fj[l]
        j += 1
    for l in range(W):
        a0[l] = (a0[l] + a1[l]) + (a2[l] + a3[l])


@step_kernel
def coulomb_block(free_rate, f, dt, V, trial, fixed, pgs, lanes):
    """Implicit Coulomb friction of a block's suspension elements in one step.

    Finds, for every lane, the friction forces ``f`` (ns, W; N, tension
    positive) for which the element rates predicted at the end of the step,
    ``v = free_rate - dt W f`` (``W = B_s M^-1 B_s^T``: the element rates'
    response to element forces, hinges included through the reduced mass
    matrix), satisfy Coulomb's law element by element:

    * ``f_e = F_pull,e`` where ``v_e > 0`` (extending),
    * ``f_e = -F_comp,e`` where ``v_e < 0`` (compressing),
    * ``-F_comp,e <= f_e <= F_pull,e`` where ``v_e = 0`` (sticking).

    These are the optimality conditions of the strictly convex problem
    ``min dt f.W f / 2 - f.free_rate`` on the box ``[-F_comp, F_pull]``, so
    the solution exists and is unique.  Every element then dissipates:
    ``f_e v_e >= 0``.  ``V`` is the :class:`~vbi_env.coupling.system.VehicleTables`.

    1. Every lane starts from the one-element solutions
       ``clip(free_rate / (dt W_ee), -F_comp, F_pull)``.
    2. A vehicle (a coupled block of ``W``) whose one-element solutions all
       lie strictly inside their boxes is tried with every element stuck,
       ``f = W^-1 free_rate / dt`` on its friction elements
       (:func:`_try_stuck`); where those forces lie strictly inside their
       boxes too, they are the solution (``v = 0``) and the vehicle is done.
       On a smooth road the trucks are stuck in most steps.
    3. The rest sweeps by projected Gauss-Seidel until no force moved by more
       than :data:`COULOMB_TOLERANCE` of its level (at most
       :data:`COULOMB_MAX_SWEEPS` sweeps), over-relaxed by
       :data:`COULOMB_RELAXATION` from a lane's first sweep that moved more
       than :data:`COULOMB_SLOW_RATIO` of the one before; a lane that has
       converged keeps its forces while the others sweep on.

    The lanes run side by side, and a lane's arithmetic depends on its own
    values only, so its forces are bit-identical alone or in any block.
    ``trial``, ``fixed`` (ns, W) and ``pgs`` (:data:`PGS_ROWS`, W) are
    scratch; ``pgs[PGS_SWEEPS]`` returns each lane's sweeps plus one (1: no
    sweep was needed).
    """
    ns = f.shape[0]
    W = lane_count(lanes, f.shape[1])
    inv_dt = 1.0 / dt
    f_pull, f_comp, inv_w_diag = V.spring_fpull, V.spring_fcomp, V.spring_w_inv_diag
    relax, last, moved, active, acc, sweeps = (pgs[PGS_RELAX], pgs[PGS_LAST], pgs[PGS_MOVED], pgs[PGS_ACTIVE],
                                               pgs[PGS_SUM], pgs[PGS_SWEEPS])
    for e in range(ns):
        fe, ve, xe = f[e], free_rate[e], fixed[e]
        lo, hi, d = -f_comp[e], f_pull[e], inv_w_diag[e]
        for l in range(W):
            fe[l] = _clip(ve[l] * inv_dt * d, lo, hi)
            xe[l] = 0.0
    for l in range(W):
        sweeps[l] = 1.0
        active[l] = 1.0
    if ns < 2:
        return
    _try_stuck(free_rate, f, inv_dt, V, trial, fixed, pgs, W)
    n_active = 0
    for l in range(W):
        relax[l] = 1.0
        last[l] = np.inf
        n_active += 1 if active[l] != 0.0 else 0
    if n_active == 0:
        return
    for sweep in range(COULOMB_MAX_SWEEPS):
        for l in range(W):
            moved[l] = 0.0
        for e in range(ns):
            level = max(f_pull[e], f_comp[e])
            fe, ve, xe = f[e], free_rate[e], fixed[e]
            if level == 0.0 or _all_set(xe, W):
                continue
            _row_times_forces(V.spring_w, e, V.spring_w_lo[e], V.spring_w_hi[e], f, pgs, W)
            lo, hi, d = -f_comp[e], f_pull[e], inv_w_diag[e]
            for l in range(W):
                new = _clip(fe[l] + relax[l] * ((ve[l] * inv_dt - acc[l]) * d), lo, hi)
                on = active[l] != 0.0 and xe[l] == 0.0
                moved[l] = max(moved[l], abs(new - fe[l]) / level) if on else moved[l]
                fe[l] = new if on else fe[l]
        for l in range(W):
            if active[l] == 0.0:
                continue
            if moved[l] <= COULOMB_TOLERANCE:
                active[l] = 0.0
                sweeps[l] = sweep + 2.0
                n_active -= 1
                continue
            if moved[l] > COULOMB_SLOW_RATIO * last[l]:
                relax[l] = COULOMB_RELAXATION
            last[l] = moved[l]
        if n_active == 0:
            return
    for l in range(W):
        if active[l] != 0.0:
            sweeps[l] = COULOMB_MAX_SWEEPS + 1.0


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _all_set(flags, W):
    """True if ``flags[l] != 0`` for every lane."""
    for l in range(W):
        if flags[l] == 0.0:
            return False
    return True


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _inside(x, lo, hi):
    """1.0 if ``lo < x < hi``, else 0.0."""
    return 1.0 if (x > lo and x < hi) else 0.0


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _try_stuck(free_rate, f, inv_dt, V, trial, fixed, pgs, W):
    """Step 2 of :func:`coulomb_block`: per vehicle block (``b`` to
    ``stuck_hi[b]``) whose one-element forces ``f`` all lie strictly inside their
    boxes, the forces with every friction element stuck,
    ``trial = stuck_inv free_rate / dt``; where they all lie strictly inside
    too, they replace ``f`` and the block's ``fixed`` become 1.  A lane whose
    every friction element is fixed leaves the sweeps (``pgs[PGS_ACTIVE] = 0``)."""
    ns = f.shape[0]
    f_pull, f_comp = V.spring_fpull, V.spring_fcomp
    # rows the sweeps set for themselves after this trial serve as its scratch
    try_, ok, left = pgs[PGS_MOVED], pgs[PGS_LAST], pgs[PGS_SUM + 1]
    for l in range(W):
        left[l] = 0.0
    b = 0
    while b < ns:
        b_hi = V.stuck_hi[b]
        for l in range(W):
            try_[l] = 1.0 if V.stuck_ok[b] != 0 else 0.0
        n_try = 0.0
        for e in range(b, b_hi):
            if V.stuck_inv[e, e] != 0.0:                # a friction element of a solvable block
                fe = f[e]
                lo, hi = -f_comp[e], f_pull[e]
                for l in range(W):
                    try_[l] = try_[l] * _inside(fe[l], lo, hi)
        for l in range(W):
            n_try += try_[l]
        if n_try > 0.0:
            for l in range(W):
                ok[l] = try_[l]
            for e in range(b, b_hi):
                if V.stuck_inv[e, e] == 0.0:
                    continue
                te = trial[e]
                for l in range(W):
                    te[l] = 0.0
                for j in range(b, b_hi):
                    cj, vj = V.stuck_inv[e, j], free_rate[j]
                    for l in range(W):
                        te[l] += cj * vj[l]
                lo, hi = -f_comp[e], f_pull[e]
                for l in range(W):
                    te[l] = te[l] * inv_dt
                    ok[l] = ok[l] * _inside(te[l], lo, hi)
            for e in range(b, b_hi):
                if V.stuck_inv[e, e] == 0.0:
                    continue
                fe, te, xe = f[e], trial[e], fixed[e]
                for l in range(W):
                    fe[l] = te[l] if ok[l] != 0.0 else fe[l]
                    xe[l] = ok[l]
        for e in range(b, b_hi):
            if max(f_pull[e], f_comp[e]) > 0.0:
                xe = fixed[e]
                for l in range(W):
                    left[l] += 1.0 - xe[l]
        b = b_hi
    for l in range(W):
        if left[l] == 0.0:
            pgs[PGS_ACTIVE, l] = 0.0


@nb.njit(cache=True, error_model="numpy", fastmath=FAST)
def coulomb_lane(free_rate, f, dt, V):
    """:func:`coulomb_block` for one member's elements (``V`` its
    :class:`~vbi_env.coupling.system.VehicleTables`): ``free_rate`` and ``f``
    (ns,); returns the sweeps taken plus one."""
    ns = f.shape[0]
    pgs = np.empty((PGS_ROWS, 1))
    out = np.empty((ns, 1))
    coulomb_block(np.ascontiguousarray(free_rate).reshape((ns, 1)), out, dt, V, np.empty((ns, 1)),
                  np.empty((ns, 1)), pgs, (0,))
    f[:] = out[:, 0]
    return int(pgs[PGS_SWEEPS, 0])


# ----------------------------------------------------------- block scratch
class TimePart(NamedTuple):
    """Time-only quantities of a block at one time (W = lanes)."""

    x_m: np.ndarray             # (nw, W) wheel positions along the deck
    xdot_mps: np.ndarray        # (nw, W) their rates (direction x speed)
    on: np.ndarray              # (nw, W) 1.0 on the deck, 0.0 off
    phi: np.ndarray             # (nw, N, W) mode shapes at the wheels (0 off the deck)
    dphi: np.ndarray            # (nw, N, W) mode slopes
    psi: np.ndarray             # (nw, W, M) low-rank residual shapes (0 off the deck), a lane's modes contiguous
    cell: np.ndarray            # (nw, W) int: deck-table cell of each wheel
    frac: np.ndarray            # (nw, W) fraction in it
    line: np.ndarray            # (W,) int, scratch: wheel line per lane
    road_m: np.ndarray          # (nw, W) road height r
    road_rate_mps: np.ndarray   # (nw, W) v r'(x)
    accel_mps2: np.ndarray      # (nv, W) vehicle accelerations
    any_on: np.ndarray          # (nw,) int: 1 if the wheel is on the deck in some lane (else phi, psi = 0)


class StageWork(NamedTuple):
    """Right-hand-side scratch of a block."""

    force_N: np.ndarray         # (nw, W) wheel forces of the last evaluation
    force0_N: np.ndarray        # (nw, W) without the residual deflection
    g: np.ndarray               # (M,) residual coordinates of the lane being solved
    g_sum: np.ndarray           # (M,) their unsigned sums sum_w psi_m F_w, built during a sweep
    ures_m: np.ndarray          # (nw, W) residual deflection under each wheel, solved once per step
    scratch: np.ndarray         # (2, W) lane accumulators
    wheels_on: np.ndarray       # (nw,) int, wheels on the deck in the lane being solved
    gen: np.ndarray             # (nq, W) generalised vehicle forces
    spring_N: np.ndarray        # (ns, W) suspension element extensions, then forces
    spring_rate: np.ndarray     # (ns, W) their extension rates
    friction_N: np.ndarray      # (ns, W) Coulomb friction forces of the step (coulomb_friction), held over its stages
    free_rate: np.ndarray       # (ns, W) element rates at the end of the step without friction
    stuck_N: np.ndarray         # (ns, W) scratch of coulomb_block: the forces with every element stuck
    fixed: np.ndarray           # (ns, W) scratch of coulomb_block: 1 where those were the solution
    pgs: np.ndarray             # (PGS_ROWS, W) per-lane scratch of coulomb_block


def make_time_part(S, lanes):
    nw = S.vehicle.wheel_xi.shape[0]
    nv = S.vehicle.n_vehicles
    nm = S.bridge.omega.shape[0]
    nr = S.bridge.psi.shape[2]
    return TimePart(np.zeros((nw, lanes)), np.zeros((nw, lanes)), np.zeros((nw, lanes)),
                    np.zeros((nw, nm, lanes)), np.zeros((nw, nm, lanes)), np.zeros((nw, lanes, nr)),
                    np.zeros((nw, lanes), dtype=np.int64), np.zeros((nw, lanes)), np.zeros(lanes, dtype=np.int64),
                    np.zeros((nw, lanes)), np.zeros((nw, lanes)), np.zeros((nv, lanes)),
                    np.zeros(nw, dtype=np.int64))


def make_stage_work(S, lanes):
    nw = S.vehicle.wheel_xi.shape[0]
    nq = S.vehicle.minv.shape[0]
    nr = S.bridge.psi.shape[2]
    ns = S.vehicle.bs_idx.shape[0]
    return StageWork(np.zeros((nw, lanes)), np.zeros((nw, lanes)), np.zeros(nr), np.zeros(nr),
                     np.zeros((nw, lanes)), np.zeros((2, lanes)), np.zeros(nw, dtype=np.int64),
                     np.zeros((max(nq, 1), lanes)), np.zeros((ns, lanes)), np.zeros((ns, lanes)),
                     np.zeros((ns, lanes)), np.zeros((ns, lanes)), np.zeros((ns, lanes)), np.zeros((ns, lanes)),
                     np.zeros((PGS_ROWS, lanes)))


make_time_part_jit = nb.njit(cache=True)(make_time_part)
make_stage_work_jit = nb.njit(cache=True)(make_stage_work)


# ------------------------------------------------------------- time part
@nb.njit(cache=True, inline="always")
def ix(i):
    """An array index known to be >= 0, as unsigned: numba then emits no
    negative-index wraparound for it (for indices loaded from arrays, LLVM
    cannot prove the sign, and the wraparound code dominated the scalar
    table lookups)."""
    return np.uint64(i)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _cell(x, inv_dx, n):
    """Cell index and fraction of ``x`` on the grid ``k dx``, k = 0..n-1
    (clamped), given ``inv_dx = 1 / dx``."""
    g = min(max(x * inv_dx, 0.0), n - 1.0)
    i = min(int(g), n - 2)
    return i, g - i


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _grid_cell(x, inv_dx, k0, n):
    """Cell index and fraction of ``x`` on the global grid ``k dx`` for a table
    holding the samples ``k0 .. k0 + n - 1`` (clamped to it): the fraction
    comes from ``x / dx`` alone, so it is the same whichever ``k0`` the table
    starts at."""
    g = x * inv_dx
    kg = math.floor(g)
    i = int(kg) - k0
    f = g - kg
    if i < 0:
        return 0, 0.0
    if i > n - 2:
        return n - 2, 1.0
    return i, f


@nb.njit(cache=True, inline="always")
def segment_at(K, b, v, t):
    """Index of the travel segment of vehicle ``v`` of member ``b`` that holds
    time ``t`` (s): the last one starting at or before ``t``, or the first
    (valid before it) when none does."""
    k = K.n_seg[b, v] - 1
    while k > 0 and K.seg_t[b, v, ix(k)] > t:
        k -= 1
    return ix(k)


@step_kernel
def vehicle_travel(t, members, K, s_out, v_out, a_out):
    """Front-axle travel (m), speed (m/s) and acceleration (m/s^2) of every
    vehicle of the block's members at their times ``t`` (W,): outputs (nv, W).

    Each vehicle's travel is a chain of segments starting at ``seg_t``: a
    constant acceleration ``a`` (``s = s_k + v_k tau + a tau^2 / 2``) or,
    where ``seg_g != 0``, a speed linear in the travel (``dv/ds = g``:
    ``v = v_k e^{g tau}``, ``s = s_k + v_k (e^{g tau} - 1) / g``, with
    ``expm1``: near the speed limits the env's slopes are ~1e-15 1/s, where
    ``exp(g tau) - 1`` is pure round-off).
    """
    nv = s_out.shape[0]
    seg_t, seg_s, seg_v, seg_a, seg_g = K.seg_t, K.seg_s, K.seg_v, K.seg_a, K.seg_g
    for l in range(t.shape[0]):
        b = ix(members[l])
        tl = t[l]
        for v in range(nv):
            k = segment_at(K, b, v, tl)
            tau = tl - seg_t[b, v, k]
            g = seg_g[b, v, k]
            v0 = seg_v[b, v, k]
            if g != 0.0:
                em1 = math.expm1(g * tau)
                s_out[v, l] = seg_s[b, v, k] + v0 * em1 / g
                v_out[v, l] = v0 * (1.0 + em1)
                a_out[v, l] = g * v0 * (1.0 + em1)
            else:
                a = seg_a[b, v, k]
                s_out[v, l] = seg_s[b, v, k] + v0 * tau + 0.5 * a * tau * tau
                v_out[v, l] = v0 + a * tau
                a_out[v, l] = a


@step_kernel
def time_part(t, members, S, K, tp, s_v, v_v, lanes, with_residual):
    """Fill ``tp`` (:class:`TimePart`) for the block's members at times ``t``;
    the residual shapes ``psi`` only if ``with_residual`` (times at which the
    residual loop is solved)."""
    V, Bt, O = S.vehicle, S.bridge, S.options
    nw = V.wheel_xi.shape[0]
    nm = Bt.omega.shape[0]
    nr = Bt.psi.shape[2]
    nx = Bt.phi.shape[1]
    npsi = Bt.psi.shape[1]
    W = lane_count(lanes, t.shape[0])
    L = Bt.length
    phi_t, dphi_t, psi_t = Bt.phi, Bt.dphi, Bt.psi
    x_m, xdot, on_, cell, frac = tp.x_m, tp.xdot_mps, tp.on, tp.cell, tp.frac
    phi, dphi, psi = tp.phi, tp.dphi, tp.psi
    road, road_k0, road_row = K.road, K.road_k0, K.road_row
    direction, x_entry, wheel_line, wheel_track = K.direction, K.x_entry, K.wheel_line, K.wheel_track
    road_m, road_rate = tp.road_m, tp.road_rate_mps
    wheel_vehicle, wheel_xi = V.wheel_vehicle, V.wheel_xi
    n_road = road.shape[1]
    inv_dx, inv_dr, inv_road = 1.0 / Bt.dx_tab, 1.0 / Bt.dx_res, 1.0 / O.road_dx
    vehicle_travel(t, members, K, s_v, v_v, tp.accel_mps2)
    line = tp.line
    any_on = tp.any_on
    for w in range(nw):
        veh = ix(wheel_vehicle[w])
        xi = wheel_xi[w]
        for l in range(W):
            b = ix(members[l])
            d = direction[b, veh]
            x = x_entry[b, veh] + d * (s_v[veh, l] + xi)
            x_m[w, l] = x
            xdot[w, l] = d * v_v[veh, l]
            on_[w, l] = 1.0 if (x >= 0.0 and x <= L) else 0.0
            line[l] = wheel_line[b, w]
            cell[w, l], frac[w, l] = _cell(x, inv_dx, nx)
        on_somewhere = False
        for l in range(W):
            on_somewhere = on_somewhere or on_[w, l] != 0.0
        any_on[w] = 1 if on_somewhere else 0
        if not on_somewhere:        # off the deck in every lane (~3/4 of the wheel-steps): no lookups
            for j in range(nm):
                for l in range(W):
                    phi[w, j, l] = 0.0
                    dphi[w, j, l] = 0.0
        else:
            # the lookups are scalar gathers: only the lanes with the wheel on the deck do them
            # (in a block of members at other speeds and entry times, a wheel on the deck in
            # some lane is on it in ~1 lane of 4)
            for l in range(W):
                if on_[w, l] != 0.0:
                    i = ix(cell[w, l])
                    i1 = ix(cell[w, l] + 1)
                    f = frac[w, l]
                    ln = ix(line[l])
                    for j in range(nm):
                        phi[w, j, l] = (1.0 - f) * phi_t[ln, i, j] + f * phi_t[ln, i1, j]
                        dphi[w, j, l] = (1.0 - f) * dphi_t[ln, i, j] + f * dphi_t[ln, i1, j]
                else:
                    for j in range(nm):
                        phi[w, j, l] = 0.0
                        dphi[w, j, l] = 0.0
        if nr > 0 and with_residual and on_somewhere:       # off the deck everywhere: psi unused
            for l in range(W):
                if on_[w, l] != 0.0:
                    i, f = _cell(x_m[w, l], inv_dr, npsi)
                    i0, i1 = ix(i), ix(i + 1)
                    ln = ix(line[l])
                    for m in range(nr):
                        psi[w, l, m] = (1.0 - f) * psi_t[ln, i0, m] + f * psi_t[ln, i1, m]
                else:
                    for m in range(nr):
                        psi[w, l, m] = 0.0
        for l in range(W):
            b = ix(members[l])
            h = ix(2 * wheel_track[b, w])
            i, f = _grid_cell(x_m[w, l], inv_road, road_k0[b], n_road)
            i0, i1 = ix(i), ix(i + 1)
            u = ix(road_row[b])
            road_m[w, l] = (1.0 - f) * road[u, i0, h] + f * road[u, i1, h]
            road_rate[w, l] = xdot[w, l] * ((1.0 - f) * road[u, i0, h + 1] + f * road[u, i1, h + 1])


# --------------------------------------------------------- modal formulas
@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def modal_acceleration(q, v, omega2, two_zeta_omega, load_per_mass):
    """``q_j'' = -2 zeta_j w_j q_j' - w_j^2 q_j + f_j / M_j`` of one mode (the
    one place of this formula: :func:`rhs` and the bridge-only free vibration
    of :mod:`vbi_env.solver.fixed_step` both call it)."""
    return -two_zeta_omega * v - omega2 * q + load_per_mass


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def modal_effect(Y, row0, col, modal_e):
    """Modal part ``sum_j q_j E_j`` of one effect, with ``q_j = Y[row0 + j, col]``
    (``modal_e`` (N,): the effect's modal values ``E_j``)."""
    val = 0.0
    for j in range(modal_e.shape[0]):
        val += Y[row0 + j, col] * modal_e[j]
    return val


# ------------------------------------------------------------ wheel forces
@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _add_wheel(acc, psi_wl, f):
    """``acc_m += psi_m(x_w) F_w`` for one wheel of one lane (acc, psi_wl (M,))."""
    for m in range(acc.shape[0]):
        acc[m] += psi_wl[m] * f


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _dot(a, b):
    """``sum_m a_m b_m`` (a, b (M,)) as four interleaved partial sums: a chain
    of dependent additions a quarter as long as a plain running sum's (the
    back-substitution of the residual loop waited on it), and a fixed order,
    so a member's result does not depend on its block."""
    n = a.shape[0]
    n4 = n - n % 4
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    for m in range(0, n4, 4):
        s0 += a[m] * b[m]
        s1 += a[m + 1] * b[m + 1]
        s2 += a[m + 2] * b[m + 2]
        s3 += a[m + 3] * b[m + 3]
    for m in range(n4, n):
        s0 += a[m] * b[m]
    return (s0 + s1) + (s2 + s3)


@step_kernel
def wheel_forces(y, S, tp, sw, lanes, solve_residual):
    """Wheel forces of the block (into ``sw.force_N``) at states ``y`` (n, W).

    ``solve_residual``: solve the residual loop (``n_iter`` fixed-point sweeps
    of the low-rank flexibility) and keep the residual deflection under each
    wheel in ``sw.ures_m``; else reuse that deflection (the algebraic loop is
    solved once per step, which the verification bounds: the fixed-step solver
    solves it at each step's first stage, the reference at every evaluation).
    """
    V, Bt, O = S.vehicle, S.bridge, S.options
    nq = V.minv.shape[0]
    nm = Bt.omega.shape[0]
    nw = V.wheel_xi.shape[0]
    nr = Bt.psi.shape[2]
    F0, F, g = sw.force0_N, sw.force_N, sw.g
    phi, dphi, psi, xdot = tp.phi, tp.dphi, tp.psi, tp.xdot_mps
    road, road_rate = tp.road_m, tp.road_rate_mps
    bw_idx, bw_val, P, kt, ct = V.bw_idx, V.bw_val, V.static_load, V.tyre_k, V.tyre_c
    psi_sign = Bt.psi_sign
    on_ = tp.on
    unilateral = O.unilateral
    W = lane_count(lanes, y.shape[1])
    u = sw.scratch[0]
    ud = sw.scratch[1]
    any_on = tp.any_on
    if len(lanes) == 1:
        # a lone member: the compression's sums in registers (as in rhs's springs)
        for w in range(nw):
            a = road[w, 0]
            r = road_rate[w, 0]
            if any_on[w] != 0:
                for j in range(nm):
                    qj = y[nq + j, 0]
                    a -= phi[w, j, 0] * qj
                    r -= phi[w, j, 0] * y[2 * nq + nm + j, 0] + dphi[w, j, 0] * xdot[w, 0] * qj
            for c in range(bw_idx.shape[1]):
                k = bw_idx[w, c]
                val = bw_val[w, c]
                a -= val * y[ix(k), 0]
                r -= val * y[ix(nq + nm + k), 0]
            f0 = P[w] + kt[w] * a + ct[w] * r
            F0[w, 0] = f0
            F[w, 0] = max(f0, 0.0) if unilateral else f0
    else:
        for w in range(nw):
            for l in range(W):
                u[l] = road[w, l]
                ud[l] = road_rate[w, l]
            if any_on[w] != 0:          # else phi = dphi = 0: the deck terms vanish
                for j in range(nm):
                    qj = y[nq + j]
                    vj = y[2 * nq + nm + j]
                    for l in range(W):
                        u[l] -= phi[w, j, l] * qj[l]
                        ud[l] -= phi[w, j, l] * vj[l] + dphi[w, j, l] * xdot[w, l] * qj[l]
            for c in range(bw_idx.shape[1]):
                k = bw_idx[w, c]
                val = bw_val[w, c]
                zk = y[ix(k)]
                vk = y[ix(nq + nm + k)]
                for l in range(W):
                    u[l] -= val * zk[l]
                    ud[l] -= val * vk[l]
            for l in range(W):
                f0 = P[w] + kt[w] * u[l] + ct[w] * ud[l]
                F0[w, l] = f0
                F[w, l] = max(f0, 0.0) if unilateral else f0
    if nr == 0:
        return
    ures = sw.ures_m
    if not solve_residual:
        for w in range(nw):
            for l in range(W):
                f = F0[w, l] - kt[w] * ures[w, l] * on_[w, l]
                F[w, l] = max(f, 0.0) if unilateral else f
        return
    # per lane, over the lane's own wheels on the deck (in a block of members at other
    # speeds and entry times, a wheel on the deck somewhere is on it in ~1 lane of 4): the
    # products run along the contiguous residual modes of the lane; the residual
    # coordinates g_m = s_m sum_w psi_m(x_w) F_w, and sweep k's back-substitution and
    # sweep k + 1's sums in one pass over the wheels
    act = sw.wheels_on
    acc = sw.g_sum
    for l in range(W):
        n_act = 0
        for w in range(nw):
            ures[w, l] = 0.0
            if on_[w, l] != 0.0:
                act[n_act] = w
                n_act += 1
        if n_act == 0:
            continue
        acc[:] = 0.0
        for a in range(n_act):
            w = ix(act[a])
            _add_wheel(acc, psi[w, l], F[w, l])
        for it in range(O.n_iter):
            more = it + 1 < O.n_iter
            for m in range(nr):
                g[m] = acc[m] * psi_sign[m]
            if more:
                acc[:] = 0.0
            for a in range(n_act):
                w = ix(act[a])
                psi_wl = psi[w, l]
                u_w = _dot(psi_wl, g)
                ures[w, l] = u_w
                f = F0[w, l] - kt[w] * u_w
                F[w, l] = max(f, 0.0) if unilateral else f
                if more:
                    _add_wheel(acc, psi_wl, F[w, l])


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _subtract_element_forces(gen, bs_idx, bs_val, forces, W):
    """``gen -= B_s^T forces``: the suspension elements' forces ``forces``
    (ns, W) on the generalised vehicle forces ``gen`` (nq, W), ``B_s`` in its
    sparse rows ``bs_idx``, ``bs_val``."""
    for e in range(bs_idx.shape[0]):
        fe = forces[e]
        for c in range(bs_idx.shape[1]):
            gk = gen[ix(bs_idx[e, c])]
            val = bs_val[e, c]
            for l in range(W):
                gk[l] -= val * fe[l]


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _add_inverse_mass_times(dy, off, minv, minv_lo, minv_hi, gen, W):
    """``dy[off:off + nq] += M^-1 gen``: accelerations of the generalised
    forces ``gen`` (nq, W), row i of ``M^-1`` zero outside ``minv_lo[i]:minv_hi[i]``."""
    for i in range(minv.shape[0]):
        dv = dy[off + i]
        for c in range(minv_lo[i], minv_hi[i]):
            mic = minv[i, c]
            gc = gen[c]
            for l in range(W):
                dv[l] += mic * gc[l]


# ----------------------------------------------------------- right-hand side
@step_kernel
def rhs(y, dy, S, tp, sw, lanes, solve_residual):
    """State derivative ``dy`` (n, W) of the block at states ``y`` (n, W) and
    the time part ``tp``; leaves the wheel forces in ``sw.force_N``.

    ``solve_residual`` marks the first stage of a step: the residual loop is
    solved there (:func:`wheel_forces`), and with the Coulomb law the step's
    friction is not known yet and left out (:func:`coulomb_friction` adds it
    to that stage's slopes); the other stages add the friction held in
    ``sw.friction_N``."""
    V, Bt, O = S.vehicle, S.bridge, S.options
    nq = V.minv.shape[0]
    nm = Bt.omega.shape[0]
    nw = V.wheel_xi.shape[0]
    W = lane_count(lanes, y.shape[1])
    wheel_forces(y, S, tp, sw, lanes, solve_residual)
    F = sw.force_N
    gen = sw.gen
    phi = tp.phi
    any_on = tp.any_on
    accel = tp.accel_mps2
    bs_idx, bs_val, bw_idx, bw_val = V.bs_idx, V.bs_val, V.bw_idx, V.bw_val
    minv, minv_lo, minv_hi = V.minv, V.minv_lo, V.minv_hi
    long_gen, dof_vehicle, static_load = V.long_gen, V.dof_vehicle, V.static_load
    spring_k, spring_c, spring_fpull, spring_fcomp = V.spring_k, V.spring_c, V.spring_fpull, V.spring_fcomp
    omega, zeta, modal_mass = Bt.omega, Bt.zeta, Bt.modal_mass
    v_reg = O.v_reg
    law = O.friction_law
    if law == FRICTION_COULOMB and solve_residual:
        law = FRICTION_NONE
    held = sw.friction_N
    off_v = nq + nm
    for i in range(nq):
        lg = long_gen[i]
        av = accel[ix(dof_vehicle[i])]
        gi = gen[i]
        for l in range(W):
            gi[l] = lg * av[l]
    # suspension elements in three passes, so the friction law (the software tanh) runs
    # as one flat loop: over the lanes of a block, over the elements for a lone member
    ns = bs_idx.shape[0]
    ext, rate = sw.spring_N, sw.spring_rate
    if len(lanes) == 1:
        # a lone member sums in registers: its lane loops are gone, and sums kept in the
        # arrays would chain through memory (same terms in the same order as a block's)
        for e in range(ns):
            a = 0.0
            r = 0.0
            for c in range(bs_idx.shape[1]):
                k = bs_idx[e, c]
                val = bs_val[e, c]
                a += val * y[ix(k), 0]
                r += val * y[ix(off_v + k), 0]
            ext[e, 0] = a
            rate[e, 0] = r
    else:
        for e in range(ns):
            ee, re = ext[e], rate[e]
            for l in range(W):
                ee[l] = 0.0
                re[l] = 0.0
            for c in range(bs_idx.shape[1]):
                k = bs_idx[e, c]
                val = bs_val[e, c]
                yk = y[ix(k)]
                vk = y[ix(off_v + k)]
                for l in range(W):
                    ee[l] += val * yk[l]
                    re[l] += val * vk[l]
    for e in range(ns):
        for l in range(W):
            ext[e, l] = (spring_k[e] * ext[e, l] + spring_c[e] * rate[e, l]
                         + element_friction(law, rate[e, l], spring_fpull[e], spring_fcomp[e], v_reg, held[e, l]))
    _subtract_element_forces(gen, bs_idx, bs_val, ext, W)
    for w in range(nw):
        P = static_load[w]
        Fw = F[w]
        for c in range(bw_idx.shape[1]):
            val = bw_val[w, c]
            gk = gen[ix(bw_idx[w, c])]
            for l in range(W):
                gk[l] += val * (Fw[l] - P)
    for i in range(nq):
        dq = dy[i]
        dv = dy[off_v + i]
        vi = y[off_v + i]
        for l in range(W):
            dq[l] = vi[l]
            dv[l] = 0.0
    _add_inverse_mass_times(dy, off_v, minv, minv_lo, minv_hi, gen, W)
    load = sw.scratch[0]
    for j in range(nm):
        w2 = omega[j] ** 2
        c2 = 2.0 * zeta[j] * omega[j]
        inv_m = 1.0 / modal_mass[j]
        for l in range(W):
            load[l] = 0.0
        for w in range(nw):
            if any_on[w] != 0:      # else phi = 0
                for l in range(W):
                    load[l] += F[w, l] * phi[w, j, l]
        qj = y[nq + j]
        vj = y[2 * nq + nm + j]
        for l in range(W):
            dy[nq + j, l] = vj[l]
            dy[2 * nq + nm + j, l] = modal_acceleration(qj[l], vj[l], w2, c2, load[l] * inv_m)


@step_kernel
def coulomb_friction(y, k1, dt, S, sw, lanes):
    """The Coulomb friction forces of the step from ``y`` (n, W) over ``dt``,
    into ``sw.friction_N``, and their accelerations added to the first
    stage's slopes ``k1`` (computed without them).

    Backward-Euler prediction: the element rates at the end of the step under
    every force but friction are ``v_free = B_s (q' + dt q''_1)``, with
    ``q''_1`` the first stage's accelerations; :func:`coulomb_block` finds
    the friction forces for which the rates ``v_free - dt W f`` obey
    Coulomb's law, and the step's stages hold them.  The friction cannot add
    a stiffness or damping that the step would have to resolve: the step is
    limited by the linear modes only.  As ``dt -> 0`` the forces converge to
    Coulomb friction (first order in ``dt`` at the stick-slip events).
    """
    V, Bt = S.vehicle, S.bridge
    nq = V.minv.shape[0]
    off_v = nq + Bt.omega.shape[0]
    W = lane_count(lanes, y.shape[1])
    bs_idx, bs_val, minv, minv_lo, minv_hi = V.bs_idx, V.bs_val, V.minv, V.minv_lo, V.minv_hi
    ns = bs_idx.shape[0]
    free, held, gen = sw.free_rate, sw.friction_N, sw.gen
    for e in range(ns):
        fe = free[e]
        for l in range(W):
            fe[l] = 0.0
        for c in range(bs_idx.shape[1]):
            k = ix(off_v + bs_idx[e, c])
            val = bs_val[e, c]
            yk, kk = y[k], k1[k]
            for l in range(W):
                fe[l] += val * (yk[l] + dt * kk[l])
    coulomb_block(free, held, dt, V, sw.stuck_N, sw.fixed, sw.pgs, lanes)
    for i in range(nq):
        gi = gen[i]
        for l in range(W):
            gi[l] = 0.0
    _subtract_element_forces(gen, bs_idx, bs_val, held, W)
    _add_inverse_mass_times(k1, off_v, minv, minv_lo, minv_hi, gen, W)


# ----------------------------------------------------------------- effects
@step_kernel
def effect_values(y, members, S, K, tp, F, dyn, stat, lanes):
    """Dynamic and static (crawl) values (E, W) of every effect at states ``y``
    with wheel forces ``F`` (nw, W) and the time part ``tp`` of that time.

    The effect tables are laid out (line, x, effect), so one table cell of a
    wheel holds every effect's value side by side."""
    V, Ef = S.vehicle, S.effect
    nq = V.minv.shape[0]
    nw = V.wheel_xi.shape[0]
    ne = Ef.modal.shape[0]
    W = lane_count(lanes, y.shape[1])
    res, inf = Ef.residual, Ef.influence
    for e in range(ne):
        modal_e = Ef.modal[e]
        for l in range(W):
            dyn[e, l] = modal_effect(y, nq, l, modal_e)
            stat[e, l] = 0.0
    for w in range(nw):
        P = V.static_load[w]
        for l in range(W):
            on = tp.on[w, l]
            if on == 0.0:
                continue
            line = ix(K.wheel_line[members[l], w])
            i = ix(tp.cell[w, l])
            i1 = ix(tp.cell[w, l] + 1)
            f = tp.frac[w, l]
            a = F[w, l] * (1.0 - f)
            c = F[w, l] * f
            pa = P * (1.0 - f)
            pc = P * f
            for e in range(ne):
                dyn[e, l] += a * res[line, i, e] + c * res[line, i1, e]
                stat[e, l] += pa * inf[line, i, e] + pc * inf[line, i1, e]


# ------------------------------------------------------------- cost model
class FlopCount(NamedTuple):
    """Floating-point operations of one RK4 step of one member, counted from
    the formulation (the loops above; a multiply-add counts 2, the software
    tanh 40, the Coulomb friction at one sweep)."""

    step: float             # every wheel on the deck: the formulation's count
    deck_per_wheel: float   # of which one wheel on the deck adds (the kernels skip it off the deck)
    tail_step: float        # a bridge-only step (every wheel past the deck for good)

    def crossing(self, n_wheels: int, n_steps: int, on_wheel_steps: float, tail_steps: int) -> float:
        """Flops of a crossing of ``n_steps`` steps whose wheels are on the deck
        ``on_wheel_steps`` wheel-steps in all and whose last ``tail_steps``
        steps are the bridge alone: the work the member itself needs."""
        off_deck_step = self.step - n_wheels * self.deck_per_wheel
        return ((n_steps - tail_steps) * off_deck_step + on_wheel_steps * self.deck_per_wheel
                + tail_steps * self.tail_step)


def flop_count(S) -> FlopCount:
    """The :class:`FlopCount` of the tables ``S``.

    Per step: two time parts (t + dt/2 without, t + dt with the residual
    shapes), four right-hand sides, one solve of the residual loop
    (``n_iter`` sweeps of two low-rank products) and three reuses, the
    effects once, the RK4 updates, the Coulomb friction once.  The deck part of a wheel: its mode-shape
    lookups in both time parts, its residual shapes, its deck terms in the
    four tyre compressions and modal loads, its share of the residual loop,
    its effect terms.
    """
    V, Bt, Ef, O = S.vehicle, S.bridge, S.effect, S.options
    nw = V.wheel_xi.shape[0]
    nm = Bt.omega.shape[0]
    nr = Bt.psi.shape[2]
    nq = V.minv.shape[0]
    ns, cs = V.bs_idx.shape
    cw = V.bw_idx.shape[1]
    ne = Ef.modal.shape[0]
    n = 2 * (nq + nm)
    time_part = nw * (8 + 2 * nm * 6 + 2 * 6)                         # kinematics, shapes, road
    residual_shapes = nw * nr * 6
    wheels = nw * (nm * 8 + cw * 4 + 8)                               # u, u', z, z', tyre force
    law = O.friction_law
    springs = ns * (cs * 4 + 6 + (40 if law == FRICTION_SMOOTH else 0) + cs * 2)   # extension, rate, law, scatter
    # Coulomb, once per step: free rates, the one-element start and one sweep (the fewest; a
    # sticking element takes more), the friction's accelerations
    w_span = int((V.spring_w_hi - V.spring_w_lo).sum())
    coulomb = (ns * (cs * 3 + 4) + 2 * w_span + ns * 6 + ns * cs * 2 + 2 * int((V.minv_hi - V.minv_lo).sum())
               if law == FRICTION_COULOMB else 0)
    vehicle = nw * cw * 3 + 2 * int((V.minv_hi - V.minv_lo).sum()) + nq
    bridge = nm * (nw * 2 + 6)
    rhs = wheels + springs + vehicle + bridge
    solve = O.n_iter * nw * nr * 4 + nw * 4
    reuse = nw * 4
    effects = ne * (nm * 2 + nw * 12)
    rk4 = n * 10
    step = 2 * time_part + residual_shapes + 4 * rhs + solve + 3 * reuse + effects + rk4 + coulomb
    deck = 2 * (2 * nm * 6) + nr * 6 + 4 * (nm * 8 + nm * 2) + O.n_iter * nr * 4 + ne * 12
    tail = nm * (4 * 8 + 10) + ne * nm * 2                          # 4 stages and the update per mode; effects
    return FlopCount(float(step), float(deck), float(tail))
