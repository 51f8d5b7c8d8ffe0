"""Drive-by monitoring outputs of a recorded crossing.

Three histories a drive-by study reads from the vehicle instead of the bridge:

* the vertical acceleration (m/s^2) of every wheel centre (the axle at that
  wheel) and of every vehicle body at its reference point (the point its
  ``heave`` DOF follows) or at sensor points ``xi`` along it;
* the contact-point response: the deck's deflection (m, down positive) under
  every wheel on the deck, the modal part ``sum_j Phi_j(x_w, y_w) q_j`` plus,
  with the quasi-static correction, the residual deflection
  ``sum_v R(x_w, y_w; x_v, y_v) F_v`` of the wheel forces on the deck, both
  from the tables the solver itself interpolates (the residual in its
  low-rank form), so it is the deflection the tyres were loaded by.

The accelerations are exact, not differenced: the vehicle's equations of
motion ``M q'' = -B_s^T f_s + B_w^T (F - P) + g a_long`` are evaluated on the
recorded states ``q, q'``, wheel forces ``F`` and travel accelerations
``a_long``, with the suspension force ``f_s = k e + c e' + f_friction(e')``
of each element's extension ``e = B_s q``.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .coupling.kernels import FRICTION_COULOMB, FRICTION_SMOOTH, coulomb_lane


class DriveByHistory(NamedTuple):
    """Drive-by histories of one crossing (H recorded rows).

    Attributes
    ----------
    wheel_acc_mps2 : (H, W) vertical acceleration of each wheel centre (m/s^2,
        up positive), wheels in ``system.wheel_names`` order.
    body_acc_mps2 : (H, K) vertical acceleration of each body (m/s^2, up
        positive) at its reference point; ``body_names`` names the columns
        ``"<v>/<module>"``.
    contact_deflection_m : (H, W) deck deflection under each wheel (m, down
        positive; 0 where the wheel is off the deck).
    vehicle_acc : (H, nq) generalised accelerations ``q''`` of the vehicle DOFs
        (m/s^2 or rad/s^2), in the order of the vehicles' ``dof_names``.
    body_names : tuple of str
    """

    wheel_acc_mps2: np.ndarray
    body_acc_mps2: np.ndarray
    contact_deflection_m: np.ndarray
    vehicle_acc: np.ndarray
    body_names: tuple


def _friction_N(rate_mps: np.ndarray, f_pull_N: np.ndarray, f_comp_N: np.ndarray, v_reg_mps: float) -> np.ndarray:
    """The ``"smooth"`` law: regularised Coulomb friction of the suspension elements (N, tension
    positive), the solver's law ``F_pull max(s, 0) + F_comp min(s, 0)`` with
    ``s = tanh(v / v_reg)``; zero when ``v_reg <= 0``."""
    if v_reg_mps <= 0.0:
        return np.zeros_like(rate_mps)
    s = np.tanh(rate_mps / v_reg_mps)
    return f_pull_N * np.maximum(s, 0.0) + f_comp_N * np.minimum(s, 0.0)


def vehicle_accelerations(system, state: np.ndarray, wheel_force_N: np.ndarray,
                          travel_acc_mps2: np.ndarray) -> np.ndarray:
    """Generalised accelerations ``q''`` (H, nq) of the batch's vehicle DOFs.

    Parameters
    ----------
    system : CoupledSystem
    state : (H, n_state) recorded states ``[q_veh, q_bridge, q_veh', q_bridge']``.
    wheel_force_N : (H, W) wheel contact forces (N, compression positive).
    travel_acc_mps2 : (H, n_vehicles) longitudinal acceleration of each vehicle (m/s^2).
    """
    V, lay = system.tables.vehicle, system.layout
    q, v = state[:, lay.vehicle_q], state[:, lay.vehicle_v]
    nq = q.shape[1]
    Bs = np.zeros((V.bs_idx.shape[0], nq))
    np.add.at(Bs, (np.arange(Bs.shape[0])[:, None], V.bs_idx), V.bs_val)
    Bw = np.zeros((V.bw_idx.shape[0], nq))
    np.add.at(Bw, (np.arange(Bw.shape[0])[:, None], V.bw_idx), V.bw_val)
    ext, rate = q @ Bs.T, v @ Bs.T
    options = system.tables.options
    smooth = options.friction_law == FRICTION_SMOOTH
    f_s = V.spring_k * ext + V.spring_c * rate + (
        _friction_N(rate, V.spring_fpull, V.spring_fcomp, options.v_reg) if smooth else 0.0)
    gen = -f_s @ Bs + (wheel_force_N - V.static_load) @ Bw + V.long_gen * travel_acc_mps2[:, V.dof_vehicle]
    acc = gen @ V.minv.T
    if options.friction_law == FRICTION_COULOMB and rate.shape[1]:
        f_c = coulomb_friction_N(V, rate + system.dt_s * (acc @ Bs.T), system.dt_s)
        acc = acc - (f_c @ Bs) @ V.minv.T
    return acc


def coulomb_friction_N(V, free_rate_mps: np.ndarray, dt_s: float) -> np.ndarray:
    """The Coulomb friction forces (H, ns; N, tension positive) the solver holds
    over the step that starts at each recorded state: its own implicit solve
    (:func:`vbi_env.coupling.kernels.coulomb_lane`) on the element rates that
    the step would reach without friction, ``free_rate_mps`` (H, ns)."""
    f = np.zeros_like(free_rate_mps)
    free = np.ascontiguousarray(free_rate_mps)
    for h in range(free.shape[0]):
        coulomb_lane(free[h], f[h], dt_s, V)
    return f


def _line_table(table: np.ndarray, lines: np.ndarray, x_m: np.ndarray, dx_m: float) -> np.ndarray:
    """Linear interpolation of ``table`` (n_lines, n_x, M) at ``x_m`` (H, W) on
    each wheel's line ``lines`` (W,), as the solver samples it: (H, W, M)."""
    n = table.shape[1]
    g = np.clip(x_m / dx_m, 0.0, n - 1.0)
    cell = np.minimum(g.astype(np.int64), n - 2)
    frac = (g - cell)[..., None]
    return (1.0 - frac) * table[lines, cell] + frac * table[lines, cell + 1]


def contact_deflection_m(system, member: int, wheel_x_m: np.ndarray, modal_q: np.ndarray,
                         wheel_force_N: np.ndarray) -> np.ndarray:
    """Deck deflection (m, down positive) under each wheel, (H, W), from the
    solver's own tables: the mode shapes along the wheel lines and the
    low-rank residual flexibility ``R ~ psi S psi^T``.

    Parameters
    ----------
    system : CoupledSystem
    member : int
        The batch member.
    wheel_x_m : (H, W) wheel positions along the deck (m).
    modal_q : (H, N) modal coordinates.
    wheel_force_N : (H, W) wheel forces (N), loading the residual deflection.
    """
    Bt = system.tables.bridge
    lines = system.kin.wheel_line[member]
    on = (wheel_x_m >= 0.0) & (wheel_x_m <= Bt.length)
    u = np.einsum("hwn,hn->hw", _line_table(Bt.phi, lines, wheel_x_m, Bt.dx_tab), modal_q)
    if Bt.psi.shape[2] > 0:
        psi = _line_table(Bt.psi, lines, wheel_x_m, Bt.dx_res) * on[..., None]         # (H, W, M)
        g = np.einsum("hwm,hw->hm", psi, wheel_force_N) * Bt.psi_sign
        u += np.einsum("hwm,hm->hw", psi, g)
    return np.where(on, u, 0.0)


def body_dofs(system) -> tuple[tuple, np.ndarray, np.ndarray]:
    """Names ``"<v>/<module>"``, heave and pitch DOF indices (into the batch's
    vehicle DOFs; pitch -1 where the body has none) of every vehicle body."""
    names, heave, pitch = [], [], []
    offset = 0
    for v, veh in enumerate(system.vehicles):
        dofs = list(veh.dof_names)
        for i, d in enumerate(dofs):
            parts = d.split("/")
            if len(parts) == 2 and parts[1] == "heave":
                names.append(f"{v}/{parts[0]}")
                heave.append(offset + i)
                p = f"{parts[0]}/pitch"
                pitch.append(offset + dofs.index(p) if p in dofs else -1)
        offset += len(dofs)
    return tuple(names), np.array(heave, dtype=np.int64), np.array(pitch, dtype=np.int64)


def body_point_acceleration(result, body: str, xi_m: float) -> np.ndarray:
    """Vertical acceleration (m/s^2, (H,)) of body ``body`` (``"<v>/<module>"``,
    as in :attr:`DriveByHistory.body_names`) at the sensor point ``xi_m`` (m,
    forward of its reference point, the frame of its axles' ``xi``):
    ``z'' + xi theta''`` with heave ``z`` (up) and pitch ``theta`` (nose up)."""
    from .errors import ScenarioError

    names, heave, pitch = body_dofs(result.system)
    if body not in names:
        raise ScenarioError(f"body = {body!r}: expected one of {', '.join(names)}")
    k = names.index(body)
    acc = result.history["vehicle_acc"]
    out = acc[:, heave[k]].copy()
    if pitch[k] >= 0:
        out += float(xi_m) * acc[:, pitch[k]]
    elif xi_m != 0.0:
        raise ScenarioError(f"xi = {xi_m!r}: body {body!r} has no pitch DOF; only xi = 0 is defined")
    return out


def driveby_history(system, member: int, hist: dict) -> DriveByHistory:
    """The drive-by histories of member ``member`` from its recorded ``hist``
    (keys ``time_s, state, wheel_force_N, wheel_x_m``)."""
    from .coupling.system import travel_state

    t = np.asarray(hist["time_s"], float)
    _, _, a_long = travel_state(system.kin, t, np.full(t.size, member, dtype=np.int64))
    acc = vehicle_accelerations(system, hist["state"], hist["wheel_force_N"], a_long)
    V = system.tables.vehicle
    Bw = np.zeros((V.bw_idx.shape[0], acc.shape[1]))
    np.add.at(Bw, (np.arange(Bw.shape[0])[:, None], V.bw_idx), V.bw_val)
    names, heave, _ = body_dofs(system)
    deflection = contact_deflection_m(system, member, hist["wheel_x_m"],
                                      hist["state"][:, system.layout.bridge_q], hist["wheel_force_N"])
    return DriveByHistory(acc @ Bw.T, acc[:, heave], deflection, acc, names)
