"""Assembly of a batch of crossings into the arrays the kernels integrate.

A *batch* is B crossings that share the bridge, the vehicle types (in the same
order) and the effects, but may differ in speeds, entry times, directions,
lateral positions and road profiles.  :func:`build_system` turns them into

* ``Tables`` - constant arrays shared by the batch (vehicle matrices, bridge
  tables per wheel line, effect tables), and
* ``Kinematics`` - per-member arrays (vehicle travel, lanes, road samples),

both plain named tuples of numpy arrays that numba compiles against.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..bridge.base import Effect, ModalBridge
from ..errors import ScenarioError
from ..road.base import RoadProfile
from ..vehicles.model import VehicleModel
from .kernels import FRICTION_LAWS, vehicle_travel
from .speed_profile import profile_segments, time_at_travel


class VehicleTables(NamedTuple):
    """Constant arrays of the batch's vehicles (stacked block-diagonally)."""

    minv: np.ndarray            # (nq, nq) inverse vehicle mass matrix (block diagonal)
    minv_lo: np.ndarray         # (nq,) int: row i of minv is zero outside columns minv_lo[i]:minv_hi[i]
    minv_hi: np.ndarray         # (nq,)
    bs_idx: np.ndarray          # (ns, c) sparse rows of B_s (suspension extensions): DOF indices
    bs_val: np.ndarray          # (ns, c) and values
    spring_k: np.ndarray        # (ns,) N/m
    spring_c: np.ndarray        # (ns,) N s/m
    spring_fpull: np.ndarray    # (ns,) N, friction level in extension
    spring_fcomp: np.ndarray    # (ns,) N, friction level in compression
    spring_w: np.ndarray        # (ns, ns) 1/kg, W = B_s M^-1 B_s^T: element rate response to element forces
    spring_w_lo: np.ndarray     # (ns,) int: row e of spring_w is zero outside columns spring_w_lo[e]:spring_w_hi[e]
    spring_w_hi: np.ndarray     # (ns,)
    spring_w_inv_diag: np.ndarray  # (ns,) kg, 1 / W_ee (0 for an element that moves no mass)
    stuck_hi: np.ndarray        # (ns,) int: end of the coupled block of W holding element e (blocks are contiguous)
    stuck_ok: np.ndarray        # (ns,) int: 1 if that block's every-element-stuck system is solvable
    stuck_inv: np.ndarray       # (ns, ns) kg: per block, W^-1 on its friction elements (0 elsewhere)
    bw_idx: np.ndarray          # (nw, c) sparse rows of B_w (wheel-centre heave)
    bw_val: np.ndarray
    tyre_k: np.ndarray          # (nw,) N/m
    tyre_c: np.ndarray          # (nw,) N s/m
    static_load: np.ndarray     # (nw,) N
    wheel_xi: np.ndarray        # (nw,) m from the vehicle's front axle (<= 0)
    wheel_vehicle: np.ndarray   # (nw,) int, vehicle index
    long_gen: np.ndarray        # (nq,) generalised force per unit acceleration of the DOF's vehicle (N / (m/s^2))
    dof_vehicle: np.ndarray     # (nq,) int, vehicle index of each DOF
    n_vehicles: int


class BridgeTables(NamedTuple):
    """Modal data and sampled deck tables of the bridge."""

    omega: np.ndarray           # (N,) rad/s
    zeta: np.ndarray            # (N,)
    modal_mass: np.ndarray      # (N,)
    length: float               # m
    dx_tab: float               # m, grid of phi / dphi / effect tables
    phi: np.ndarray             # (n_lines, n_x, N) mode shapes along each wheel line
    dphi: np.ndarray            # (n_lines, n_x, N) their x slopes (1/m)
    dx_res: float               # m, grid of the residual shapes
    psi: np.ndarray             # (n_lines, n_r, M) low-rank residual shapes (sqrt(m/N)): R ~ psi S psi^T
    psi_sign: np.ndarray        # (M,) +-1, S


class EffectTables(NamedTuple):
    """Per effect: modal effects and the exact residual / static influence lines."""

    modal: np.ndarray           # (E, N) E_j
    residual: np.ndarray        # (n_lines, n_x, E) R_E
    influence: np.ndarray       # (n_lines, n_x, E) I_E


class SolverOptions(NamedTuple):
    n_iter: int                 # fixed-point sweeps of the residual loop
    unilateral: bool            # F = max(F, 0)
    v_reg: float                # friction regularisation velocity (m/s) of the smooth law
    road_dx: float              # m, grid of the road samples
    friction_law: int           # kernels.FRICTION_NONE / FRICTION_SMOOTH / FRICTION_COULOMB


class Tables(NamedTuple):
    """Constant arrays of a batch, grouped (see kernels.py for their use)."""

    vehicle: VehicleTables
    bridge: BridgeTables
    effect: EffectTables
    options: SolverOptions


class Kinematics(NamedTuple):
    """Per-member arrays.  The travel of vehicle v of member b is a chain of
    ``n_seg[b, v]`` segments starting at times ``seg_t`` with travel ``seg_s``
    (front axle past its entry end, m) and speed ``seg_v`` (m/s), then either
    constant acceleration ``seg_a`` (m/s^2) or, where ``seg_g != 0``, speed
    linear in the travel with slope ``seg_g = dv/ds`` (1/s).  Closed-loop
    control rewrites them between integration calls."""

    seg_t: np.ndarray           # (B, nv, S)
    seg_s: np.ndarray           # (B, nv, S)
    seg_v: np.ndarray           # (B, nv, S)
    seg_a: np.ndarray           # (B, nv, S)
    seg_g: np.ndarray           # (B, nv, S)
    n_seg: np.ndarray           # (B, nv) int
    direction: np.ndarray       # (B, nv) +1 / -1
    x_entry: np.ndarray         # (B, nv) 0 or L
    wheel_line: np.ndarray      # (B, nw) index into BridgeTables.phi / psi
    wheel_track: np.ndarray     # (B, nw) road track 0 / 1
    road_k0: np.ndarray         # (B,) int, grid index (x = k road_dx) of the first sample of the member's row
    road_row: np.ndarray        # (B,) int, the member's row of road
    road: np.ndarray            # (U, n_road, 4) one row per distinct road: per sample, (height m, slope)
                                # of track 0, then of track 1 (an axle's two wheels read one cache line)


@dataclass(frozen=True)
class StateLayout:
    """Where each part lives in a state vector ``y = [q_veh, q_bridge, q_veh', q_bridge']``."""

    n_vehicle_dof: int
    n_modes: int

    @property
    def n_state(self) -> int:
        return 2 * (self.n_vehicle_dof + self.n_modes)

    @property
    def vehicle_q(self) -> slice:
        return slice(0, self.n_vehicle_dof)

    @property
    def bridge_q(self) -> slice:
        return slice(self.n_vehicle_dof, self.n_vehicle_dof + self.n_modes)

    @property
    def vehicle_v(self) -> slice:
        n = self.n_vehicle_dof + self.n_modes
        return slice(n, n + self.n_vehicle_dof)

    @property
    def bridge_v(self) -> slice:
        n = 2 * self.n_vehicle_dof + self.n_modes
        return slice(n, n + self.n_modes)


@dataclass(frozen=True)
class Placement:
    """How one vehicle crosses: speed (m/s), entry time (s) of its front axle at
    its entry end, direction (+1 enters at x = 0, -1 at x = L), lateral
    position (m) of its centre line from the deck edge y = 0.  ``speed_profile``
    (optional): ``(x_m, speed_mps)`` points of a scripted speed, piecewise linear
    in the front axle's travel (:mod:`.speed_profile`); ``speed_mps`` is then unused."""

    speed_mps: float
    entry_time_s: float
    direction: int
    lateral_position_m: float
    speed_profile: tuple = ()

    @property
    def max_speed_mps(self) -> float:
        """The largest speed of the crossing (m/s)."""
        return max(v for _, v in self.speed_profile) if self.speed_profile else self.speed_mps


@dataclass
class CoupledSystem:
    """A batch of crossings ready to integrate."""

    tables: Tables
    kin: Kinematics
    t0_s: np.ndarray            # (B,) start time of each member
    n_steps: np.ndarray         # (B,) steps to the end of each member
    dt_s: float
    bridge: ModalBridge
    vehicles: list
    effects: list
    dof_slices: list            # per vehicle: slice into the vehicle DOFs
    wheel_slices: list          # per vehicle: slice into the wheels
    wheel_names: list
    residual: "ResidualModes"   # the wheel-wheel residual flexibility, all ranks (psi uses the first M)

    @property
    def batch_size(self) -> int:
        return int(self.t0_s.size)

    @property
    def layout(self) -> StateLayout:
        return StateLayout(int(self.tables.vehicle.minv.shape[0]), int(self.tables.bridge.omega.size))

    @property
    def n_state(self) -> int:
        return self.layout.n_state

    @property
    def n_wheels(self) -> int:
        return int(self.tables.vehicle.wheel_xi.size)

    def initial_state(self) -> np.ndarray:
        """Every vehicle in static equilibrium, bridge at rest: zeros (B, n)."""
        return np.zeros((self.batch_size, self.n_state))

    def exact_residual_tables(self) -> Tables:
        """The tables with the full-rank residual flexibility (the sampled
        kernel reproduced exactly; for the reference solver)."""
        br = self.tables.bridge._replace(psi=self.residual.shapes, psi_sign=self.residual.signs)
        return self.tables._replace(bridge=br)


def _sparse_rows(B: np.ndarray):
    """Padded sparse form of a matrix with few non-zeros per row."""
    nnz = int((B != 0).sum(axis=1).max(initial=0))
    idx = np.zeros((B.shape[0], nnz), dtype=np.int64)
    val = np.zeros((B.shape[0], nnz))
    for r, row in enumerate(B):
        cols = np.flatnonzero(row)
        idx[r, :cols.size] = cols
        val[r, :cols.size] = row[cols]
    return idx, val


def _nonzero_span(A: np.ndarray):
    """Per row, the column range [lo, hi) outside which the row is exactly zero."""
    lo = np.zeros(A.shape[0], dtype=np.int64)
    hi = np.zeros(A.shape[0], dtype=np.int64)
    for r, row in enumerate(A):
        nz = np.flatnonzero(row)
        if nz.size:
            lo[r], hi[r] = nz[0], nz[-1] + 1
    return lo, hi


class StuckSystems(NamedTuple):
    """The every-element-stuck friction systems of the coupled blocks of ``W``
    (fields as ``stuck_*`` in :class:`VehicleTables`)."""

    hi: np.ndarray
    ok: np.ndarray
    inv: np.ndarray


#: Largest condition number of a block's stuck system that is inverted; above it
#: the block always goes through the projected Gauss-Seidel sweeps.
STUCK_CONDITION_MAX = 1e10


def stuck_systems(spring_w: np.ndarray, f_pull_N: np.ndarray, f_comp_N: np.ndarray) -> StuckSystems:
    """For every coupled block of ``W`` (a vehicle: ``W`` is block-diagonal by
    vehicle), the inverse of ``W`` restricted to its friction elements (a
    friction level and ``W_ee > 0``): with every one of them stuck, the
    implicit Coulomb step's forces are ``f = W^-1 v_free / dt``.  Blocks whose
    system is singular or worse conditioned than ``STUCK_CONDITION_MAX`` get
    ``ok = 0``."""
    ns = spring_w.shape[0]
    hi = np.zeros(ns, dtype=np.int64)
    ok = np.zeros(ns, dtype=np.int64)
    inv = np.zeros((ns, ns))
    _, reach = _nonzero_span(spring_w)
    e = 0
    while e < ns:
        end = e + 1
        while reach[e:end].max() > end:                          # grow the block while rows reach past it
            end = int(reach[e:end].max())
        hi[e:end] = end
        idx = np.arange(e, end)
        idx = idx[(np.maximum(f_pull_N[idx], f_comp_N[idx]) > 0.0) & (np.diag(spring_w)[idx] > 0.0)]
        if idx.size:
            sub = spring_w[np.ix_(idx, idx)]
            if np.linalg.cond(sub) < STUCK_CONDITION_MAX:
                inv[np.ix_(idx, idx)] = np.linalg.inv(sub)
                ok[e:end] = 1
        e = end
    return StuckSystems(hi, ok, inv)


def combine_vehicles(vehicles: list[VehicleModel]):
    """Stack several vehicles into one block-diagonal system."""
    nq = [v.n_dof for v in vehicles]
    offs = np.concatenate([[0], np.cumsum(nq)]).astype(int)
    nw = [v.n_wheels for v in vehicles]
    woffs = np.concatenate([[0], np.cumsum(nw)]).astype(int)
    total = int(offs[-1])

    def place(mats):
        rows = []
        for v, m in zip(range(len(vehicles)), mats):
            full = np.zeros((m.shape[0], total))
            full[:, offs[v]:offs[v + 1]] = m
            rows.append(full)
        return np.vstack(rows) if rows else np.zeros((0, total))

    if total:           # block diagonal (as scipy.linalg.block_diag, without importing scipy)
        M = np.zeros((total, total), np.result_type(*[v.mass_matrix for v in vehicles]))
        for v, m in enumerate(vehicles):
            M[offs[v]:offs[v + 1], offs[v]:offs[v + 1]] = m.mass_matrix
    else:
        M = np.zeros((0, 0))
    Bs = place([v.spring_B for v in vehicles])
    Bw = place([v.wheel_B for v in vehicles])
    cat = lambda name: np.concatenate([np.asarray(getattr(v, name), float) for v in vehicles])  # noqa: E731
    return dict(
        M=M, Bs=Bs, Bw=Bw,
        spring_k=cat("spring_k_N_per_m"), spring_c=cat("spring_c_Ns_per_m"),
        spring_fpull=cat("spring_F_pull_N"), spring_fcomp=cat("spring_F_comp_N"),
        tyre_k=cat("tyre_k_N_per_m"), tyre_c=cat("tyre_c_Ns_per_m"), static_load=cat("static_load_N"),
        wheel_xi=cat("wheel_xi_m"), wheel_eta=cat("wheel_eta_m"),
        wheel_vehicle=np.repeat(np.arange(len(vehicles)), nw).astype(np.int64),
        dof_slices=[slice(int(offs[i]), int(offs[i + 1])) for i in range(len(vehicles))],
        wheel_slices=[slice(int(woffs[i]), int(woffs[i + 1])) for i in range(len(vehicles))],
    )


def max_stable_rate(vehicles: list[VehicleModel], v_reg_mps: float) -> float:
    """Largest |eigenvalue| (1/s) of the linearised vehicles on rigid ground,
    with the friction's tangent damping ``max(F_pull, F_comp) / v_reg`` - what
    limits the explicit time step."""
    rate = 0.0
    for v in vehicles:
        if v.n_dof == 0:
            continue
        K = v.stiffness_matrix()
        c_fric = np.maximum(v.spring_F_pull_N, v.spring_F_comp_N) / v_reg_mps if v_reg_mps > 0 else 0.0
        C = v.damping_matrix() + v.spring_B.T @ ((c_fric * np.ones(v.n_springs))[:, None] * v.spring_B)
        Minv = np.linalg.inv(v.mass_matrix)
        n = v.n_dof
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(A)))))
    return rate


def crossing_window(vehicle: VehicleModel, p: Placement, length_m: float, approach_m: float):
    """(start, last-axle-off) times (s) of one vehicle."""
    if p.speed_profile:
        before, after = time_at_travel(p.speed_profile, [-approach_m, length_m + vehicle.length_m])
        return p.entry_time_s + float(before), p.entry_time_s + float(after)
    start = p.entry_time_s - approach_m / p.speed_mps
    leave = p.entry_time_s + (length_m + vehicle.length_m) / p.speed_mps
    return start, leave


def bridge_table_cache(bridge) -> dict:
    """The bridge's own store of sampled tables (mode shapes, influence and
    residual lines), so crossings on the same lanes reuse them: building a
    plate's tables costs about a second, a crossing a tenth of that."""
    store = bridge.__dict__.get("_vbi_tables")
    if store is None:
        store = bridge.__dict__["_vbi_tables"] = {}
    return store


def cached(store: dict, key, compute):
    """``store[key]``, computed by ``compute()`` on first use (read-only arrays)."""
    if key not in store:
        value = compute()
        for arr in (value if isinstance(value, tuple) else (value,)):
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)
        store[key] = value
    return store[key]


ROAD_BLOCK = 4096   # road samples per cached block


def road_samples(road: RoadProfile, k_lo: int, n: int, dx_m: float, blocks: dict):
    """Heights and slopes (2, n) of both tracks at ``x = (k_lo + i) dx``.

    The road is evaluated in blocks of :data:`ROAD_BLOCK` samples aligned on
    the grid ``k dx`` and kept in ``blocks`` (the road's own store, see
    :func:`road_block_cache`), so members and batches that share a road
    evaluate it once, and a sample never depends on which other members are
    in the batch.
    """
    heights = np.empty((2, n))
    slopes = np.empty((2, n))
    first, last = k_lo // ROAD_BLOCK, (k_lo + n - 1) // ROAD_BLOCK
    for blk in range(first, last + 1):
        key = (dx_m, blk)
        if key not in blocks:
            if road.x_range_m is None:
                blocks[key] = tuple(road.sample_grid(blk * ROAD_BLOCK * dx_m, dx_m, ROAD_BLOCK))
            else:           # measured profiles: held constant beyond their range
                x = np.clip((blk * ROAD_BLOCK + np.arange(ROAD_BLOCK)) * dx_m, *road.x_range_m)
                blocks[key] = (np.stack([road.height(x, 0), road.height(x, 1)]),
                               np.stack([road.slope(x, 0), road.slope(x, 1)]))
        h, sl = blocks[key]
        lo = max(k_lo, blk * ROAD_BLOCK)
        hi = min(k_lo + n, (blk + 1) * ROAD_BLOCK)
        heights[:, lo - k_lo:hi - k_lo] = h[:, lo - blk * ROAD_BLOCK:hi - blk * ROAD_BLOCK]
        slopes[:, lo - k_lo:hi - k_lo] = sl[:, lo - blk * ROAD_BLOCK:hi - blk * ROAD_BLOCK]
    return heights, slopes


def road_block_cache(road) -> dict:
    """The road object's own store of sampled blocks (see :func:`road_samples`)."""
    store = road.__dict__.get("_vbi_blocks")
    if store is None:
        store = road.__dict__["_vbi_blocks"] = {}
    return store


def _lines(y_values, lateral: bool):
    """Distinct wheel lines (rounded to 1 mm) and the index of each value."""
    if not lateral:
        return np.zeros(1), np.zeros(np.shape(y_values), dtype=np.int64)
    keys = np.round(np.asarray(y_values, float), 3)
    uniq, inv = np.unique(keys, return_inverse=True)
    return uniq, inv.reshape(keys.shape).astype(np.int64)


#: Rank selection of the low-rank wheel-wheel residual flexibility: keep the
#: fewest modes M such that no wheel force changes by more than this fraction
#: of a unit force on any other wheel (``max_w k_t,w * max |R - R_M| <= tol``).
RESIDUAL_FORCE_TOLERANCE = 1e-4


@dataclass(frozen=True)
class ResidualModes:
    """Eigen-decomposition of the sampled residual flexibility among all wheel
    lines: ``R(line a, x_i; line b, x_k) = sum_m s_m psi_m(a, i) psi_m(b, k)``,
    modes ordered by decreasing ``|lambda_m|`` (``psi`` scaled by
    ``sqrt|lambda_m|``, ``s_m = sign(lambda_m)``); linear interpolation of
    ``psi`` along x reproduces the bilinear interpolation of R exactly."""

    shapes: np.ndarray          # (n_lines, n_r, n_all)
    signs: np.ndarray           # (n_all,)
    eigenvalues: np.ndarray     # (n_all,) m/N
    max_abs: float              # max |R| (m/N)

    def rank_for(self, tyre_k_max_N_per_m: float, tolerance: float = RESIDUAL_FORCE_TOLERANCE) -> int:
        """Fewest modes whose truncation meets ``tolerance`` (see
        :data:`RESIDUAL_FORCE_TOLERANCE`).  The error measure is the largest
        diagonal entry of the discarded part, which bounds every entry of it
        (Cauchy-Schwarz: the discarded part is positive semi-definite up to
        round-off)."""
        n_lines, n_r, n_all = self.shapes.shape
        if self.max_abs == 0.0 or n_all == 0:
            return 0
        sq = self.shapes.reshape(n_lines * n_r, n_all) ** 2 * self.signs
        tail = np.cumsum(sq[:, ::-1], axis=1)[:, ::-1]          # tail[:, m] = sum_{k >= m}
        err = np.abs(np.concatenate([tail, np.zeros((tail.shape[0], 1))], axis=1)).max(axis=0)
        limit = tolerance / max(tyre_k_max_N_per_m, 1e-300)
        return int(np.flatnonzero(err <= limit)[0])


def residual_modes(bridge: ModalBridge, lines_y: np.ndarray, n_points: int, cache: dict) -> ResidualModes:
    """:class:`ResidualModes` of ``bridge`` on the wheel lines ``lines_y`` (m),
    sampled at ``n_points`` along the deck (pairs of lines cached on the bridge;
    on disk too where the bridge gives a ``residual_cache_payload``, the beam, so a
    warm process does not import scipy for the eigensolve)."""
    xr = np.linspace(0.0, bridge.length_m, n_points)
    n_lines = len(lines_y)
    if not bridge.quasi_static_correction:
        return ResidualModes(np.zeros((n_lines, n_points, 0)), np.zeros(0), np.zeros(0), 0.0)

    def compute():
        big = np.empty((n_lines * n_points, n_lines * n_points))
        for a, ya in enumerate(lines_y):
            for b, yb in enumerate(lines_y):
                if b < a:
                    continue
                blk = cached(cache, ("residual", float(ya), float(yb), n_points), lambda ya=ya, yb=yb: (
                    bridge.residual_flexibility(xr, np.full_like(xr, ya), xr, np.full_like(xr, yb))))
                big[a * n_points:(a + 1) * n_points, b * n_points:(b + 1) * n_points] = blk
                big[b * n_points:(b + 1) * n_points, a * n_points:(a + 1) * n_points] = blk.T
        big = 0.5 * (big + big.T)
        import scipy.linalg             # here: 0.2-0.3 s to import

        lam, vec = scipy.linalg.eigh(big)
        order = np.argsort(-np.abs(lam))
        lam, vec = lam[order], vec[:, order]
        keep = np.abs(lam) > 1e-13 * max(np.abs(lam).max(initial=0.0), 1e-300)
        lam, vec = lam[keep], vec[:, keep]
        shapes = (vec * np.sqrt(np.abs(lam))).reshape(n_lines, n_points, lam.size)
        return ResidualModes(np.ascontiguousarray(shapes), np.sign(lam), lam, float(np.abs(big).max()))

    def compute_or_read():
        payload = bridge.residual_cache_payload()
        if payload is None:
            return compute()
        from ..cache import cache_file, read_arrays, write_arrays

        path = cache_file("residual", {**payload, "lines_y": [float(y) for y in lines_y], "n_points": int(n_points)})
        arrays = read_arrays(path)
        if arrays is not None and {"shapes", "signs", "eigenvalues", "max_abs"} <= set(arrays):
            return ResidualModes(arrays["shapes"], arrays["signs"], arrays["eigenvalues"], float(arrays["max_abs"]))
        modes = compute()
        write_arrays(path, {"shapes": modes.shapes, "signs": modes.signs, "eigenvalues": modes.eigenvalues,
                            "max_abs": np.float64(modes.max_abs)})
        return modes

    return cached(cache, ("residual_modes", tuple(float(y) for y in lines_y), n_points), compute_or_read)


def _check_options(bridge, vehicles, dt_s, contact, friction, friction_velocity_mps) -> float:
    """Solver options checked against the model; returns the friction
    regularisation velocity of the smooth law (0 for the others).

    The step must keep the stiffest vehicle mode and bridge mode inside RK4's
    stability region; the smooth law's tangent damping ``F / v_reg`` counts
    in the vehicles' modes, Coulomb friction (found implicitly per step) does
    not."""
    if dt_s <= 0:
        raise ScenarioError(f"solver.dt = {dt_s} must be positive")
    if contact not in ("unilateral", "bilateral"):
        raise ScenarioError(f"solver.contact = {contact!r} must be 'unilateral' or 'bilateral'")
    if friction not in FRICTION_LAWS:
        raise ScenarioError(f"solver.friction = {friction!r} must be one of {', '.join(map(repr, FRICTION_LAWS))}")
    v_reg = float(friction_velocity_mps) if friction == "smooth" else 0.0
    vehicle_rate = max_stable_rate(vehicles, v_reg)
    bridge_rate = float(np.max(bridge.omega))
    rate = max(vehicle_rate, bridge_rate)
    if rate * dt_s > 2.5:
        what = "vehicle mode" if vehicle_rate >= bridge_rate else f"bridge mode ({bridge.n_modes} modes)"
        raise ScenarioError(
            f"solver.dt = {dt_s} s is too large for the stiffest {what} ({rate:.0f} 1/s); "
            f"use dt <= {2.0 / rate:.2g} s")
    return v_reg


@dataclass(frozen=True)
class Travel:
    """Every member's vehicle travel: time window and travel segments (see :class:`Kinematics`)."""

    t0_s: np.ndarray            # (B,)
    t_end_s: np.ndarray         # (B,)
    seg_t: np.ndarray           # (B, nv, S)
    seg_s: np.ndarray
    seg_v: np.ndarray
    seg_a: np.ndarray
    seg_g: np.ndarray
    n_seg: np.ndarray           # (B, nv)
    direction: np.ndarray       # (B, nv)
    speed_mps: np.ndarray       # (B, nv) nominal
    lateral_m: np.ndarray       # (B, nv)


def plan_travel(vehicles, placements, length_m: float, approach_m: float, free_vibration_s: float) -> Travel:
    """Time windows and constant-speed travel of every member's vehicles: each
    starts ``approach_m`` before its entry end and the run ends
    ``free_vibration_s`` after the last axle leaves (docs: Theory, Timing of a crossing)."""
    B, nv = len(placements), len(vehicles)
    direction = np.array([[p.direction for p in row] for row in placements], dtype=float)
    speed = np.array([[p.max_speed_mps for p in row] for row in placements], dtype=float)
    entry = np.array([[p.entry_time_s for p in row] for row in placements], dtype=float)
    lateral = np.array([[p.lateral_position_m for p in row] for row in placements], dtype=float)
    if np.any(~np.isin(direction, (-1.0, 1.0))):
        raise ScenarioError("vehicles.*.direction must be +1 or -1")
    if np.any(speed <= 0) or not np.all(np.isfinite(speed)):
        bad = speed[(speed <= 0) | ~np.isfinite(speed)][0]
        raise ScenarioError(f"vehicle speed {bad} m/s must be positive")
    starts = np.empty((B, nv))
    leaves = np.empty((B, nv))
    for b in range(B):
        for v, veh in enumerate(vehicles):
            starts[b, v], leaves[b, v] = crossing_window(veh, placements[b][v], length_m, approach_m)
    t0 = starts.min(axis=1)
    t_end = leaves.max(axis=1) + free_vibration_s
    shape = (B, nv, 1)
    seg_t = np.broadcast_to(t0[:, None, None], shape).copy()
    seg_s = (speed * (t0[:, None] - entry))[:, :, None]        # travel at t0 (negative: before the deck)
    travel = Travel(t0, t_end, seg_t, seg_s, speed[:, :, None].copy(), np.zeros(shape), np.zeros(shape),
                    np.ones((B, nv), dtype=np.int64), direction, speed, lateral)
    return with_speed_profiles(travel, placements)


def with_speed_profiles(travel: Travel, placements) -> Travel:
    """The travel with every scripted ``speed_profile`` as its segment chain
    (:func:`.speed_profile.profile_segments`); unchanged if there is none."""
    chains = {(b, v): profile_segments(p.speed_profile, p.entry_time_s)
              for b, row in enumerate(placements) for v, p in enumerate(row) if p.speed_profile}
    if not chains:
        return travel
    B, nv, _ = travel.seg_t.shape
    S = max(len(c.t_s) for c in chains.values())
    arrays = [np.repeat(getattr(travel, f), S, axis=2) for f in ("seg_t", "seg_s", "seg_v", "seg_a", "seg_g")]
    n_seg = travel.n_seg.copy()
    for (b, v), chain in chains.items():
        n = len(chain.t_s)
        for arr, values in zip(arrays, chain):
            arr[b, v, :n] = values
            arr[b, v, n:] = values[-1]
        n_seg[b, v] = n
    seg_t, seg_s, seg_v, seg_a, seg_g = arrays
    return replace(travel, seg_t=seg_t, seg_s=seg_s, seg_v=seg_v, seg_a=seg_a, seg_g=seg_g, n_seg=n_seg)


@dataclass(frozen=True)
class WheelLines:
    """Lateral wheel positions grouped into lines (one table set per line)."""

    lines_y: np.ndarray         # (n_lines,) m
    wheel_line: np.ndarray      # (B, nw) int
    wheel_track: np.ndarray     # (B, nw) int, road track 0 (smaller y) / 1


def wheel_lines(bridge, V: dict, travel: Travel, names) -> WheelLines:
    """Wheel y positions checked against the deck, their lines and tracks."""
    wv = V["wheel_vehicle"]
    lateral, direction = travel.lateral_m, travel.direction
    y_w = lateral[:, wv] + direction[:, wv] * V["wheel_eta"][None, :]          # (B, nw)
    off = (y_w < -1e-9) | (y_w > bridge.width_m + 1e-9)
    if np.any(off):
        b, w = np.argwhere(off)[0]
        v = int(wv[w])
        raise ScenarioError(
            f"{names[b]}: vehicles.{v}.lateral_position = {lateral[b, v]} m puts a wheel at y = {y_w[b, w]:.2f} m, "
            f"off the deck (width {bridge.width_m} m)")
    track = (y_w > lateral[:, wv] + 1e-9).astype(np.int64)
    lines_y, line = _lines(y_w, bridge.lateral)
    return WheelLines(lines_y, line, track)


def bridge_tables(bridge, lines: WheelLines, effects, tyre_k_max: float, table_dx_m, residual_points: int,
                  residual_tolerance: float):
    """(:class:`BridgeTables`, :class:`EffectTables`, :class:`ResidualModes`) on
    the deck grid of every wheel line (cached on the bridge)."""
    L = bridge.length_m
    n_modes = bridge.n_modes
    n_lines = lines.lines_y.size
    n_x = max(257, int(np.ceil(L / (table_dx_m or 0.05))) + 1, 40 * n_modes + 1)
    xg = np.linspace(0.0, L, n_x)
    phi = np.empty((n_lines, n_x, n_modes))
    dphi = np.empty_like(phi)
    ne = len(effects)
    res_e = np.zeros((max(ne, 1), n_lines, n_x))
    inf_e = np.zeros_like(res_e)
    mod_e = np.zeros((max(ne, 1), n_modes))
    cache = bridge_table_cache(bridge)
    weight = 1.0 / (bridge.omega**2 * bridge.modal_mass)
    for e, eff in enumerate(effects):
        mod_e[e] = cached(cache, ("modal_effect", eff), lambda eff=eff: bridge.modal_effect(eff))
    for li, yl in enumerate(lines.lines_y):
        yy = np.full(n_x, yl)
        phi[li], dphi[li] = cached(cache, ("shapes", float(yl), n_x),
                                   lambda yy=yy: (bridge.mode_shapes(xg, yy), bridge.mode_slopes(xg, yy)))
        for e, eff in enumerate(effects):
            inf_e[e, li] = cached(cache, ("influence", eff, float(yl), n_x),
                                  lambda eff=eff, yy=yy: bridge.influence(eff, xg, yy))
            res_e[e, li] = (inf_e[e, li] - phi[li] @ (mod_e[e] * weight) if bridge.quasi_static_correction else 0.0)
    modes = residual_modes(bridge, lines.lines_y, residual_points, cache)
    rank = modes.rank_for(tyre_k_max, residual_tolerance)
    bt = BridgeTables(
        omega=np.asarray(bridge.omega, float), zeta=np.asarray(bridge.damping_ratio, float),
        modal_mass=np.asarray(bridge.modal_mass, float), length=float(L), dx_tab=float(xg[1] - xg[0]),
        phi=phi, dphi=dphi, dx_res=float(L / (residual_points - 1)),
        psi=np.ascontiguousarray(modes.shapes[:, :, :rank]), psi_sign=modes.signs[:rank].copy())
    return bt, EffectTables(mod_e, np.ascontiguousarray(res_e.transpose(1, 2, 0)),
                            np.ascontiguousarray(inf_e.transpose(1, 2, 0))), modes


def vehicle_tables(vehicles: list[VehicleModel]) -> tuple[VehicleTables, dict]:
    """:class:`VehicleTables` of the stacked vehicles (and the stacked dict of
    :func:`combine_vehicles`)."""
    V = combine_vehicles(vehicles)
    minv = np.linalg.inv(V["M"]) if V["M"].size else np.zeros((0, 0))
    bs_idx, bs_val = _sparse_rows(V["Bs"])
    bw_idx, bw_val = _sparse_rows(V["Bw"])
    lo, hi = _nonzero_span(minv)
    spring_w = V["Bs"] @ minv @ V["Bs"].T if minv.size else np.zeros((V["Bs"].shape[0],) * 2)
    w_lo, w_hi = _nonzero_span(spring_w)
    w_diag = np.diag(spring_w)
    w_inv_diag = np.divide(1.0, w_diag, out=np.zeros_like(w_diag), where=w_diag > 0.0)
    stuck = stuck_systems(spring_w, V["spring_fpull"], V["spring_fcomp"])
    long_gen = np.concatenate([np.asarray(getattr(v, "longitudinal_gen_N_per_mps2", np.zeros(v.n_dof)), float)
                               for v in vehicles])
    dof_vehicle = np.repeat(np.arange(len(vehicles)), [v.n_dof for v in vehicles]).astype(np.int64)
    vt = VehicleTables(
        minv=minv, minv_lo=lo, minv_hi=hi, bs_idx=bs_idx, bs_val=bs_val,
        spring_k=V["spring_k"], spring_c=V["spring_c"], spring_fpull=V["spring_fpull"],
        spring_fcomp=V["spring_fcomp"], spring_w=spring_w, spring_w_lo=w_lo, spring_w_hi=w_hi,
        spring_w_inv_diag=w_inv_diag, stuck_hi=stuck.hi, stuck_ok=stuck.ok,
        stuck_inv=stuck.inv, bw_idx=bw_idx, bw_val=bw_val,
        tyre_k=V["tyre_k"], tyre_c=V["tyre_c"], static_load=V["static_load"],
        wheel_xi=V["wheel_xi"], wheel_vehicle=V["wheel_vehicle"], long_gen=long_gen,
        dof_vehicle=dof_vehicle, n_vehicles=len(vehicles))
    return vt, V


def road_tables(roads, V: dict, travel: Travel, x_entry: np.ndarray, road_dx_m: float, travel_margin_m: float,
                names):
    """Road heights and slopes sampled along every member's wheel travel:
    ``(road_k0 (B,), road_row (B,), road (U, n, 4))``, ``road[u, k, 2 track]`` the
    height (m) and ``road[u, k, 2 track + 1]`` the slope at sample k of row u.

    Members on the same road share one row, sampled on the grid ``x = k dx``
    from its first index ``road_k0`` over the union of their travels: a batch
    of speed or timing variants holds its road once, not once per member.
    The kernels take a wheel's cell and fraction from ``x / dx`` alone, so a
    result does not depend on which row (or which other members) hold it."""
    B = len(roads)
    s0 = travel.seg_s[:, :, 0]
    span = travel.speed_mps * (travel.t_end_s - travel.t0_s)[:, None]
    d = travel.direction
    ends = np.stack([x_entry + d * (s0 + V["wheel_xi"].min()), x_entry + d * (s0 + span)])
    x_lo = ends.min(axis=0).min(axis=1) - travel_margin_m
    x_hi = ends.max(axis=0).max(axis=1) + travel_margin_m
    road_row = np.empty(B, np.int64)
    rows: dict = {}                                         # road -> [row, road, first index, last index]
    for b, road in enumerate(roads):
        if road.x_range_m is not None:
            lo, hi = road.x_range_m
            if x_lo[b] + travel_margin_m < lo or x_hi[b] - travel_margin_m > hi:
                raise ScenarioError(
                    f"{names[b]}: the road profile covers x = {lo:g}..{hi:g} m but the wheels travel "
                    f"x = {x_lo[b] + travel_margin_m:.1f}..{x_hi[b] - travel_margin_m:.1f} m")
        k_lo = int(np.floor(x_lo[b] / road_dx_m))          # grid anchored at x = 0
        k_hi = int(np.ceil(x_hi[b] / road_dx_m)) + 1
        row = rows.setdefault(id(road), [len(rows), road, k_lo, k_hi])
        row[2], row[3] = min(row[2], k_lo), max(row[3], k_hi)
        road_row[b] = row[0]
    n_road = max(k_hi - k_lo for _, _, k_lo, k_hi in rows.values()) + 1
    table = np.empty((len(rows), n_road, 4))
    row_k0 = np.array([k_lo for _, _, k_lo, _ in rows.values()], np.int64)
    for u, road, k_lo, k_hi in rows.values():
        n_u = k_hi - k_lo + 1
        heights, slopes = road_samples(road, k_lo, n_u, road_dx_m, road_block_cache(road))
        table[u, :n_u, 0::2] = heights.T
        table[u, :n_u, 1::2] = slopes.T
        table[u, n_u:] = table[u, n_u - 1]              # the tail the wheels never reach
    return row_k0[road_row], road_row, table


def build_system(bridge: ModalBridge, vehicles: list[VehicleModel], placements: list[list[Placement]],
                 roads: list[RoadProfile], effects: list[Effect], *, dt_s: float, approach_length_m: float = 50.0,
                 free_vibration_s: float = 1.0, contact: str = "unilateral", friction: str = "coulomb",
                 friction_velocity_mps: float = 0.01, n_iter: int = 3, table_dx_m: float | None = None,
                 residual_points: int = 65, road_dx_m: float = 0.005, travel_margin_m: float = 1.0,
                 residual_tolerance: float = RESIDUAL_FORCE_TOLERANCE, names=None) -> CoupledSystem:
    """Assemble B crossings (``placements[b][v]`` for vehicle v of member b).

    Phases: options and time step check, travel plan, wheel lines, bridge and
    effect tables, vehicle tables, road samples.  The road is sampled over
    every wheel's travel at the nominal speeds plus ``travel_margin_m`` at
    both ends (closed-loop control that changes the speeds should pass a
    generous margin).
    """
    B = len(placements)
    nv = len(vehicles)
    names = names or [f"member {b}" for b in range(B)]
    if B == 0 or nv == 0:
        raise ScenarioError("a crossing needs at least one vehicle")
    if any(len(p) != nv for p in placements) or len(roads) != B:
        raise ValueError("placements / roads do not match the batch")
    v_reg = _check_options(bridge, vehicles, dt_s, contact, friction, friction_velocity_mps)
    L = bridge.length_m
    travel = plan_travel(vehicles, placements, L, approach_length_m, free_vibration_s)
    vt, V = vehicle_tables(vehicles)
    lines = wheel_lines(bridge, V, travel, names)
    tyre_k_max = float(np.max(V["tyre_k"], initial=0.0))
    bt, et, modes = bridge_tables(bridge, lines, effects, tyre_k_max, table_dx_m, residual_points, residual_tolerance)
    x_entry = np.where(travel.direction > 0, 0.0, L)
    road_k0, road_row, road = road_tables(roads, V, travel, x_entry, road_dx_m, travel_margin_m, names)
    n_steps = np.ceil((travel.t_end_s - travel.t0_s) / dt_s - 1e-9).astype(np.int64)
    options = SolverOptions(n_iter=int(n_iter), unilateral=contact == "unilateral", v_reg=v_reg,
                            road_dx=float(road_dx_m), friction_law=FRICTION_LAWS[friction])
    tables = Tables(vt, bt, et, options)
    kin = Kinematics(
        seg_t=travel.seg_t, seg_s=travel.seg_s, seg_v=travel.seg_v, seg_a=travel.seg_a, seg_g=travel.seg_g,
        n_seg=travel.n_seg, direction=travel.direction, x_entry=x_entry, wheel_line=lines.wheel_line,
        wheel_track=lines.wheel_track, road_k0=road_k0, road_row=road_row, road=road)
    wheel_names = [f"vehicle{v}/{n}" for v, veh in enumerate(vehicles) for n in veh.wheel_names]
    return CoupledSystem(tables, kin, travel.t0_s.copy(), n_steps, float(dt_s), bridge, list(vehicles),
                         list(effects), V["dof_slices"], V["wheel_slices"], wheel_names, modes)


def travel_state(kin: Kinematics, t_s: np.ndarray, members: np.ndarray | None = None):
    """Front-axle travel (m), speed (m/s) and acceleration (m/s^2), each (n, nv),
    of every vehicle of ``members`` (n,) (default: all B members, n = B) at
    times ``t_s`` (n,; a scalar is broadcast)."""
    B, nv = kin.direction.shape
    members = np.arange(B, dtype=np.int64) if members is None else np.asarray(members, np.int64)
    n = members.shape[0]
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(t_s, float), (n,)))
    out = np.empty((3, nv, n))
    vehicle_travel(t, members, kin, out[0], out[1], out[2])
    return out[0].T.copy(), out[1].T.copy(), out[2].T.copy()


def set_acceleration(kin: Kinematics, t_s: np.ndarray, acc_mps2: np.ndarray) -> None:
    """Closed-loop control: from time ``t_s`` (B,) on, every vehicle moves with
    constant acceleration ``acc_mps2`` (B, nv).  Rebases the travel in place to
    one constant-acceleration segment; the caller bounds the acceleration so
    the speed stays in its limits."""
    s, v, _ = travel_state(kin, t_s)
    kin.seg_t[:, :, 0] = np.asarray(t_s, float)[:, None]
    kin.seg_s[:, :, 0] = s
    kin.seg_v[:, :, 0] = v
    kin.seg_a[:, :, 0] = acc_mps2
    kin.seg_g[:, :, 0] = 0.0
    kin.n_seg[:] = 1
