"""Longitudinal dynamics (model-spec 2.5): load transfer under braking against
hand-derived rigid-body statics, written here independently of the virtual-work
assembly of :mod:`vbi_env.vehicles.longitudinal` (moment balances of each module
about its ground point, with the hinge's vertical and longitudinal forces)."""
from __future__ import annotations

import numpy as np
import pytest

import tomllib

from vbi_env.vehicles import load_vehicle, vehicle_file
from vbi_env.vehicles.static_loads import G_MPS2

DECEL_MPS2 = -5.0     # hard braking


def _axle_mass(ax) -> float:
    return ax["mass"] * (len(ax["eta"]) if ax["kind"] == "wheel" else 1)


def hand_statics(data: dict, a_mps2: float, tyre_share: dict | None = None) -> dict:
    """Ground load (N) of every load-sharing group of a tractor + trailer under the
    acceleration ``a`` (m/s^2), each group's resultant at the mean xi of its axles.

    Per module (with its axles, rigid), quasi-static with d'Alembert forces,
    moments about the ground point below its CG (x forward, z up, nose-up +):
    ``sum_g xi_g P_g + s xi_h V = sum_k m_k g xi_k - sum_k m_k a h_k + s h_k X``
    and ``sum_g P_g + s V = sum_k m_k g`` (s = +1 trailer, -1 tractor), where V
    (up on the trailer) and X (forward on the trailer, at the hinge height) are
    the hinge forces.  The tyre forces act at the road (no moment about the
    ground point); ``X`` = trailer inertia minus the trailer's tyre forces, the
    tyre forces split by ``tyre_share`` (group -> fraction of ``M_total a``).
    """
    tractor, trailer = data["modules"]
    hinge = data["hinges"][0]
    h_ax, h_k = data["longitudinal"]["axle_height"], hinge["height"]

    def groups(m):
        out = {}
        for ax in m["axles"]:
            out.setdefault(ax["group"], []).append(ax["xi"])
        return out

    def masses(m):        # (mass, xi, height) of every body of the module
        return [(m["mass"], 0.0, m["cg_height"])] + [(_axle_mass(ax), ax["xi"], h_ax) for ax in m["axles"]]

    names = list(groups(tractor)) + list(groups(trailer))
    M_total = sum(mk for m in (tractor, trailer) for mk, _, _ in masses(m))
    m_trailer = sum(mk for mk, _, _ in masses(trailer))
    X = 0.0
    if tyre_share is not None:
        X = m_trailer * a_mps2 - sum(tyre_share[g] for g in groups(trailer)) * M_total * a_mps2
    A, b = np.zeros((4, len(names) + 1)), np.zeros(4)
    for row, m, s, xi_h in ((0, tractor, -1.0, hinge["xi_front"]), (2, trailer, 1.0, hinge["xi_rear"])):
        for g, xis in groups(m).items():
            A[row, names.index(g)] = 1.0
            A[row + 1, names.index(g)] = np.mean(xis)
        A[row:row + 2, -1] = (s, s * xi_h)
        b[row] = sum(mk for mk, _, _ in masses(m)) * G_MPS2
        b[row + 1] = sum(mk * (G_MPS2 * xi - a_mps2 * h) for mk, xi, h in masses(m)) + s * h_k * X
    return dict(zip(names, np.linalg.solve(A, b)[:-1]))


def _axle_stiffness(data: dict, ax: dict) -> float:
    """Vertical stiffness of an axle at the body (N/m): its springs in series with its tyres."""
    k_s = data["suspensions"][ax["suspension"]]["k_s"]
    k_t = data["tyres"][ax["tyre"]]["k_t"]
    n = len(ax["eta"]) if ax["kind"] == "wheel" else 2
    return n * k_s * k_t / (k_s + k_t)


def compliant_statics(data: dict, a_mps2: float, tyre_share: dict) -> list:
    """Change of every axle's ground load (N, modules in file order, axles front to rear)
    under the acceleration ``a``: each module a rigid body on its axles' springs in
    series with their tyres (heave z, nose-up pitch theta, load change
    ``-k (z + xi theta)``), joined by the hinge (``z_r + xi_r theta_r = z_f + xi_f theta_f``).
    The same moment balances as :func:`hand_statics`, with compatibility instead of
    load sharing (the bogies of the model have no equalizers)."""
    tractor, trailer = data["modules"]
    hinge = data["hinges"][0]
    h_ax, h_k = data["longitudinal"]["axle_height"], hinge["height"]
    mods = [(m, sorted(m["axles"], key=lambda ax: -ax["xi"])) for m in (tractor, trailer)]
    M_total = sum(m["mass"] + sum(_axle_mass(ax) for ax in axl) for m, axl in mods)
    m_trailer = trailer["mass"] + sum(_axle_mass(ax) for ax in trailer["axles"])
    share_trailer = sum(v for g, v in tyre_share.items() if any(ax["group"] == g for ax in trailer["axles"]))
    X = (m_trailer - share_trailer * M_total) * a_mps2
    # unknowns [z_f, th_f, z_r, th_r, V]
    A, b = np.zeros((5, 5)), np.zeros(5)
    for j, ((m, axl), s, xi_h) in enumerate(zip(mods, (-1.0, 1.0), (hinge["xi_front"], hinge["xi_rear"]))):
        for ax in axl:
            k = _axle_stiffness(data, ax)
            A[2 * j, 2 * j:2 * j + 2] += (-k, -k * ax["xi"])
            A[2 * j + 1, 2 * j:2 * j + 2] += (-k * ax["xi"], -k * ax["xi"] ** 2)
        A[2 * j:2 * j + 2, 4] = (s, s * xi_h)
        bodies = [(m["mass"], m["cg_height"])] + [(_axle_mass(ax), h_ax) for ax in axl]
        b[2 * j + 1] = -sum(mk * a_mps2 * h for mk, h in bodies) + s * h_k * X
    A[4, :4] = (-1.0, -hinge["xi_front"], 1.0, hinge["xi_rear"])
    z = np.linalg.solve(A, b)
    return [-_axle_stiffness(data, ax) * (z[2 * j] + ax["xi"] * z[2 * j + 1])
            for j, (_, axl) in enumerate(mods) for ax in axl]


def model_wheel_loads(vehicle, a_mps2: float) -> np.ndarray:
    """Quasi-static ground loads (N) of the assembled model on a rigid road:
    ``K q = a * longitudinal_gen`` (friction off), wheel load ``P - k_t B_w q``."""
    q = np.linalg.solve(vehicle.stiffness_matrix(rigid_ground=True), a_mps2 * vehicle.longitudinal_gen_N_per_mps2)
    return vehicle.static_load_N - vehicle.tyre_k_N_per_m * (vehicle.wheel_B @ q)


@pytest.mark.parametrize("name", ["scania-48t", "goldhofer-106t"])
def test_braking_load_transfer_matches_hand_statics(name):
    """Every axle within 1 % of the compliant rigid-module statics (in fact to 1e-6),
    the total equal to the weight, the load-sharing group statics (equal loads within a bogie) within 5 %."""
    data = tomllib.loads(vehicle_file(name).read_text())
    vehicle = load_vehicle(name)
    axles = [ax for m in data["modules"] for ax in sorted(m["axles"], key=lambda ax: -ax["xi"])]
    n_wheels = [len(ax["eta"]) if ax["kind"] == "wheel" else 2 for ax in axles]
    static = hand_statics(data, 0.0)
    W = sum(static.values())
    share = {g: P / W for g, P in static.items()}
    wheel = model_wheel_loads(vehicle, DECEL_MPS2)
    edges = np.cumsum([0] + n_wheels)
    got = np.array([wheel[i:j].sum() for i, j in zip(edges[:-1], edges[1:])])
    static_axle = np.array([vehicle.static_load_N[i:j].sum() for i, j in zip(edges[:-1], edges[1:])])
    expected = static_axle + np.array(compliant_statics(data, DECEL_MPS2, share))
    weight = vehicle.total_mass_kg * G_MPS2
    assert got.sum() == pytest.approx(weight, rel=1e-9)
    np.testing.assert_allclose(got, expected, rtol=1e-6)
    assert got[0] > static_axle[0] * 1.05      # braking loads the steer axle noticeably
    sharing = hand_statics(data, DECEL_MPS2, share)
    assert sum(sharing.values()) == pytest.approx(weight, rel=1e-9)
    for g, P in sharing.items():
        model_g = sum(f for f, ax in zip(got, axles) if ax["group"] == g)
        print(f"{name} {g}: static {static[g]:.0f} N, model {model_g:.0f} N, load-sharing statics {P:.0f} N")
        assert model_g == pytest.approx(P, rel=0.05)   # the bogies carry moment without equalizers


def test_single_rigid_body_closed_form():
    """One rigid body on two axles: dP_front = m |a| h / L_wheelbase (model-spec 2.5)."""
    from vbi_env.vehicles import assemble

    h, a1, a2, m = 1.5, 2.0, -3.0, 10000.0
    axle = dict(kind="solid", mass=1e-6, roll_inertia=1.0, spring_track=1.8, tyre_track=1.8,
                suspension="s", tyre="t")
    data = dict(name="box", max_speed_kmh=80.0, suspensions={"s": dict(k_s=1e6, c_s=0, F_pull=0, F_comp=0)},
                tyres={"t": dict(k_t=2e6, c_t=0)}, longitudinal=dict(axle_height=0.5),
                modules=[dict(name="body", mass=m, pitch_inertia=1e4, roll_inertia=1e4, cg_height=h,
                              axles=[dict(axle, xi=a1), dict(axle, xi=a2)])])
    veh = assemble(data, "box")
    wheel = model_wheel_loads(veh, DECEL_MPS2)
    dP_front = wheel[:2].sum() - veh.static_load_N[:2].sum()
    assert dP_front == pytest.approx(m * abs(DECEL_MPS2) * h / (a1 - a2), rel=1e-6)
