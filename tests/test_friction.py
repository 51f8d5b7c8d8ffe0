"""Coulomb friction of the suspension elements: the implicit set-valued solve,
its dissipation, stability at large steps and convergence, through the kernels."""
import dataclasses

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import lsq_linear

import vbi_env
from vbi_env.coupling.kernels import COULOMB_MAX_SWEEPS, COULOMB_TOLERANCE, LANES, coulomb_lane
from vbi_env.coupling.system import vehicle_tables
from vbi_env.errors import ScenarioError
from vbi_env.road.profiles import SmoothRoad
from vbi_env.scenario import scenario_from_dict, with_overrides
from vbi_env.vehicles import load_vehicle

from .verification.friction_rigs import Oscillator, oscillator_model, run_on_approach

BEAM = {"model": "beam", "spans": [20.0], "EI": 1.2e10, "mass_per_length": 25000.0, "width": 12.3, "n_modes": 3}


def bump_scenario(friction, dt, height=0.02, v_reg=0.01):
    return scenario_from_dict({
        "name": "bump", "free_vibration": 0.3, "bridge": BEAM,
        "road": {"profile": "smooth", "approach_length": 8.0, "bumps": [{"x": -1.0, "length": 1.0, "height": height}]},
        "solver": {"dt": dt, "friction": friction, "friction_velocity": v_reg},
        "vehicles": [{"type": "scania-48t", "speed_kmh": 60.0, "lateral_position": 3.0}],
        "effects": [{"name": "mid", "kind": "deflection", "x": 10.0}]})


def solve(vt, free_rate, dt):
    f = np.zeros(free_rate.size)
    sweeps = coulomb_lane(free_rate, f, dt, vt)
    return f, sweeps


@pytest.mark.parametrize("name", ["scania-48t", "goldhofer-106t"])
@pytest.mark.parametrize("dt", [0.001, 0.004])
def test_coulomb_solve_is_the_unique_box_constrained_minimum(name, dt):
    """The friction forces are the minimiser of ``dt f.W f / 2 - f.v_free`` on
    ``[-F_comp, F_pull]`` (found here by scipy's bounded least squares on the
    Cholesky factor of W), and obey Coulomb's law on the predicted rates:
    at a level only when moving that way, inside the levels only when stuck,
    so ``f_e v_e >= 0`` element by element."""
    vt, _ = vehicle_tables([load_vehicle(name)])
    L = np.linalg.cholesky(vt.spring_w)
    rng = np.random.default_rng(3)
    stuck = slipping = 0
    for _ in range(40):
        free = rng.normal(size=vt.spring_w.shape[0]) * dt * 3000.0 * np.diag(vt.spring_w)   # stick and slip mixed
        f, sweeps = solve(vt, free, dt)
        assert sweeps <= COULOMB_MAX_SWEEPS
        b = scipy.linalg.solve_triangular(L, free / dt, lower=True)
        ref = lsq_linear(L.T, b, bounds=(-vt.spring_fcomp, vt.spring_fpull), tol=1e-14, method="bvls").x
        np.testing.assert_allclose(f, ref, atol=1e-6 * vt.spring_fpull.max())
        v = free - dt * vt.spring_w @ f
        scale = dt * np.diag(vt.spring_w) * vt.spring_fpull          # rate change of a level's force over dt
        at_pull, at_comp = np.isclose(f, vt.spring_fpull), np.isclose(f, -vt.spring_fcomp)
        inside = ~(at_pull | at_comp)
        tol = 10 * COULOMB_TOLERANCE                                 # the sweeps stop within their tolerance
        assert np.all(v[at_pull] >= -tol * scale[at_pull]) and np.all(v[at_comp] <= tol * scale[at_comp])
        assert np.all(np.abs(v[inside]) <= tol * scale[inside])
        assert np.all(f * v >= -tol * scale * vt.spring_fpull)       # every element dissipates
        stuck += inside.sum()
        slipping += (~inside).sum()
    assert stuck > 50 and slipping > 50                              # both regimes were exercised


def _bvls(vt, free, dt):
    """The box-constrained minimum of ``dt f.W f / 2 - f.v_free`` by scipy's bounded least squares."""
    L = np.linalg.cholesky(vt.spring_w)
    b = scipy.linalg.solve_triangular(L, free / dt, lower=True)
    return lsq_linear(L.T, b, bounds=(-vt.spring_fcomp, vt.spring_fpull), tol=1e-14, method="bvls").x


@pytest.mark.parametrize("dt", [0.0005, 0.002])
def test_stuck_trucks_are_solved_exactly_without_sweeps(dt):
    """Two trucks whose elements all stick (small free rates): the forces are
    ``W^-1 v_free / dt`` to round-off (bounded least squares agrees), every
    predicted rate is zero, and no Gauss-Seidel sweep is taken.  With one truck
    pushed to slide, the other keeps its exact stuck forces and the sweeps
    solve the first (bounded least squares agrees)."""
    vt, _ = vehicle_tables([load_vehicle("scania-48t"), load_vehicle("goldhofer-106t")])
    rng = np.random.default_rng(5)
    scale = dt * np.diag(vt.spring_w) * vt.spring_fpull          # rate change of a level's force over dt
    for _ in range(20):
        free = rng.normal(size=vt.spring_w.shape[0]) * 0.05 * scale
        f, sweeps = solve(vt, free, dt)
        assert sweeps == 1
        exact = np.linalg.solve(vt.spring_w, free / dt)
        np.testing.assert_allclose(f, exact, rtol=1e-10, atol=1e-9 * vt.spring_fpull.max())
        np.testing.assert_allclose(f, _bvls(vt, free, dt), atol=1e-6 * vt.spring_fpull.max())
        np.testing.assert_allclose(free - dt * vt.spring_w @ f, 0.0, atol=1e-12 * scale.max())
    lo, hi = vt.stuck_hi[0], vt.stuck_hi[-1]                       # the Goldhofer's block (after the Scania's)
    assert lo > 0 and hi == vt.spring_w.shape[0] and np.all(vt.stuck_ok == 1)
    free = rng.normal(size=vt.spring_w.shape[0]) * 0.05 * scale
    free[lo:] = rng.normal(size=hi - lo) * 3.0 * scale[lo:]
    f, sweeps = solve(vt, free, dt)
    assert sweeps > 1
    np.testing.assert_allclose(f[:lo], np.linalg.solve(vt.spring_w[:lo, :lo], free[:lo] / dt), rtol=1e-10)
    np.testing.assert_allclose(f, _bvls(vt, free, dt), atol=1e-6 * vt.spring_fpull.max())


def test_stuck_systems_are_per_vehicle_and_skip_elements_without_friction():
    """The stuck systems are the vehicles' blocks of ``W``, inverted on the
    elements that have a friction level; a singular block is never tried."""
    from vbi_env.coupling.system import stuck_systems

    vt, _ = vehicle_tables([load_vehicle("scania-48t"), load_vehicle("goldhofer-106t")])
    W = vt.spring_w
    n1 = int(vt.stuck_hi[0])
    assert n1 == 12 and np.all(vt.stuck_hi[:n1] == n1) and np.all(vt.stuck_hi[n1:] == W.shape[0])
    np.testing.assert_allclose(vt.stuck_inv @ W, np.eye(W.shape[0]), atol=1e-9)
    f_pull = vt.spring_fpull.copy()
    f_comp = vt.spring_fcomp.copy()
    f_pull[3] = f_comp[3] = 0.0                                   # element 3 without friction
    st = stuck_systems(W, f_pull, f_comp)
    keep = np.r_[0:3, 4:n1]
    np.testing.assert_allclose(st.inv[np.ix_(keep, keep)], np.linalg.inv(W[np.ix_(keep, keep)]), rtol=1e-9)
    assert np.all(st.inv[3] == 0.0) and np.all(st.inv[:, 3] == 0.0)
    singular = W.copy()
    singular[:n1, :n1] = np.outer(W[0, :n1], W[0, :n1])            # rank one: not solvable stuck
    st = stuck_systems(singular, vt.spring_fpull, vt.spring_fcomp)
    assert np.all(st.ok[:n1] == 0) and np.all(st.ok[n1:] == 1)


def test_one_element_is_solved_in_closed_form_with_its_two_levels():
    """One element: ``f = clip(v_free / (dt W), -F_comp, F_pull)``."""
    model = oscillator_model(Oscillator(800.0, 1e5, 0.0, 600.0, 250.0, 0.0))
    vt, _ = vehicle_tables([model])
    dt = 0.002
    for v_free, expected in ((1.0, 600.0), (-1.0, -250.0), (1e-4, 1e-4 / (dt / 800.0)), (0.0, 0.0)):
        f, _ = solve(vt, np.array([v_free]), dt)
        assert f[0] == pytest.approx(expected, rel=1e-12, abs=1e-12)


def turning_points(q):
    """Values of ``q`` at its interior local extrema (sampled history)."""
    i = np.flatnonzero((np.diff(np.sign(np.diff(q))) != 0)) + 1
    return q[i]


@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_free_decay_of_a_coulomb_oscillator_has_the_exact_turning_points_and_rest(dt):
    """``m q'' + k q + f = 0`` from ``q0 < 0`` at rest: each half cycle is a free
    oscillation about the friction's offset, ``-F_pull / k`` going up and
    ``+F_comp / k`` going down, so the turning points follow
    ``q_{n+1} = -q_n - 2 F_pull / k`` (up) and ``-q_n + 2 F_comp / k`` (down),
    and the mass stops for good at the first turning point where the spring
    force no longer exceeds the level: -0.05, 0.034, -0.026, 0.010, rest at
    -0.002 m.  Exact to 0.1 % of q0 at 1 ms and to 1 % at 10 ms (a tenth of
    the 0.63 s period)."""
    k, fp, fc, q0 = 1e5, 800.0, 400.0, -0.05
    model = oscillator_model(Oscillator(1000.0, k, 0.0, fp, fc, 0.0))
    run = run_on_approach(model, SmoothRoad(), 1.0, 3.0, dt, "coulomb", -20.0, y0=[q0, 0.0])
    q = run.state[:, 0]
    exact = [q0]
    while True:
        up = len(exact) % 2 == 1
        nxt = -exact[-1] - 2 * fp / k if up else -exact[-1] + 2 * fc / k
        exact.append(nxt)
        if (up and k * nxt <= fc) or (not up and -k * nxt <= fp):
            break
    exact = np.array(exact)             # [-0.05, 0.034, -0.026, 0.010, -0.002]
    tol = abs(q0) * (1e-3 if dt < 0.005 else 1e-2)
    got = turning_points(q)
    assert got.size >= exact.size - 2
    np.testing.assert_allclose(got[:exact.size - 2], exact[1:-1], atol=tol)
    np.testing.assert_allclose(q[-50:], exact[-1], atol=tol)          # at rest where the exact motion stops
    rate = run.state[:, 1 + 2]                                        # [q, 2 bridge modes, q', ...]
    assert np.abs(rate[-50:]).max() < 1e-6


def scania_energy(dt, friction, duration_s=3.0):
    """Mechanical energy ``q'.M q' / 2 + q.K q / 2`` (J) per step of a Scania on
    rigid ground with its dashpots removed, released with the bodies heaving at
    0.3 m/s."""
    truck = load_vehicle("scania-48t")
    truck = dataclasses.replace(truck, spring_c_Ns_per_m=0.0 * truck.spring_c_Ns_per_m,
                                tyre_c_Ns_per_m=0.0 * truck.tyre_c_Ns_per_m)
    K, M, n = truck.stiffness_matrix(), truck.mass_matrix, truck.n_dof
    v0 = np.array([0.3 if d.endswith("heave") else 0.0 for d in truck.dof_names])
    run = run_on_approach(truck, SmoothRoad(), 1.0, duration_s, dt, friction, -40.0,
                          y0=np.concatenate([np.zeros(n), v0]))
    q, v = run.state[:, :n], run.state[:, n + 2:2 * n + 2]      # rows: q_veh, 2 bridge modes, q_veh', ...
    return run.time_s, 0.5 * np.einsum("ti,ij,tj->t", v, M, v) + 0.5 * np.einsum("ti,ij,tj->t", q, K, q)


def test_friction_takes_the_energy_and_gives_none_back():
    """The only dissipation left is the friction's.  It takes 99 % of the
    energy within two seconds, after which every element sticks and the
    truck rings on its tyres without gaining energy.  Within a step the
    energy may rise where an element switches between stick and slip (the
    force is held from the step's prediction): by at most 5.2e-5 of the
    initial energy at 1 ms and half that at 0.5 ms, so the rise vanishes
    with the step.  Without friction the energy stays (RK4 loses 1e-4)."""
    t, e = scania_energy(0.001, "coulomb")
    _, e_half = scania_energy(0.0005, "coulomb")
    two = np.searchsorted(t, 2.0)
    assert e[two] < 0.01 * e[0]
    assert e[-1] <= e[two]                                        # stuck: no energy gained
    rise, rise_half = np.diff(e).max() / e[0], np.diff(e_half).max() / e_half[0]
    assert rise < 1e-4 and rise_half < 0.6 * rise                 # first order in dt
    _, lin = scania_energy(0.001, "none", duration_s=2.0)
    assert abs(lin[-1] / lin[0] - 1.0) < 1e-3


def test_coulomb_needs_no_small_step_where_the_smooth_law_does():
    """The tanh law's tangent damping F / v_reg limits explicit RK4 to steps of
    about 3 ms on the Scania's axles; the implicit Coulomb friction adds no
    such limit: its 5 ms crossing gives a DAF 1.3 % above the 1 ms one."""
    with pytest.raises(ScenarioError, match="too large"):
        vbi_env.simulate(bump_scenario("smooth", 0.005), record_history=False)
    big = vbi_env.simulate(bump_scenario("coulomb", 0.005), record_history=False).effects[0]["daf"]
    ref = vbi_env.simulate(bump_scenario("coulomb", 0.001), record_history=False).effects[0]["daf"]
    assert big == pytest.approx(ref, rel=2e-2)


def test_coulomb_converges_with_the_step_to_the_smooth_laws_limit():
    """DAF of a Scania over a 2 cm bump: the Coulomb law at dt = 1, 0.5, 0.25 ms
    converges (1.0900, 1.0893, 1.0894), and lands on the limit of the tanh law
    as v_reg -> 0, extrapolated from v_reg = 5 and 2.5 mm/s (first order,
    dt shrunk with v_reg): 1.0894."""
    coulomb = [vbi_env.simulate(bump_scenario("coulomb", dt), False).effects[0]["daf"] for dt in (1e-3, 5e-4, 2.5e-4)]
    assert abs(coulomb[0] / coulomb[2] - 1) < 1e-3
    assert abs(coulomb[1] - coulomb[2]) < 0.2 * abs(coulomb[0] - coulomb[2])
    smooth = [vbi_env.simulate(bump_scenario("smooth", dt, v_reg=v), False).effects[0]["daf"]
              for v, dt in ((0.005, 2.5e-4), (0.0025, 1.25e-4))]
    limit = 2 * smooth[1] - smooth[0]
    assert abs(coulomb[0] / limit - 1) < 2e-3
    assert abs(smooth[1] / limit - 1) > 2e-3            # while the tanh law at 2.5 mm/s is still off


def test_friction_none_is_linear_and_coulomb_is_not():
    """With bilateral contact, friction off is linear in the bump height and
    Coulomb friction is not."""
    def increment(h, friction):
        sc = with_overrides(bump_scenario(friction, 0.001, height=h), {"solver.contact": "bilateral"})
        flat = with_overrides(bump_scenario(friction, 0.001, height=0.0), {"solver.contact": "bilateral"})
        return (vbi_env.simulate(sc).history["wheel_force_N"] - vbi_env.simulate(flat).history["wheel_force_N"])

    lin1, lin2 = increment(0.005, "none"), increment(0.010, "none")
    np.testing.assert_allclose(lin2, 2.0 * lin1, atol=1e-6 * np.abs(lin2).max())
    fr1, fr2 = increment(0.005, "coulomb"), increment(0.010, "coulomb")
    assert np.abs(fr2 - 2.0 * fr1).max() > 1e-2 * np.abs(fr2).max()


def test_members_with_coulomb_friction_do_not_depend_on_their_batch():
    """More members than lanes (lanes refilled mid-run), other speeds around:
    each member's extremes and wheel-force history equal its lone run bit for bit."""
    base = vbi_env.load_scenario("vbi_env/data/scenarios/asvej_beam_scania_goldhofer.toml",
                                 {"road.approach_length": 5.0, "free_vibration": 0.2, "solver.friction": "coulomb"})
    members = [with_overrides(base, {"vehicles.0.speed_kmh": 25 + 1.8 * k, "vehicles.1.speed_kmh": 60 - 1.1 * k})
               for k in range(LANES + 5)]
    batch = vbi_env.simulate_batch(members, record_history=True)
    for k in (0, LANES + 2):
        alone = vbi_env.simulate(members[k], record_history=True)
        for a, b in zip(alone.effects, batch[k].effects):
            assert a["dynamic_extreme"] == b["dynamic_extreme"] and a["static_extreme"] == b["static_extreme"]
        assert np.array_equal(alone.history["wheel_force_N"], batch[k].history["wheel_force_N"])
