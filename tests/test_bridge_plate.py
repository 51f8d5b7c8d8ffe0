"""Plate bridge (vbi_env.bridge.plate) against analytic plate and beam results."""
from __future__ import annotations

import numpy as np
import pytest

from vbi_env.bridge import plate, plate_fe
from vbi_env.bridge.base import Effect
from vbi_env.bridge.plate import Column, PlateBridge, PlateGeometry, build_plate_bridge
from vbi_env.errors import ScenarioError

PAPER_HZ = np.array([3.43, 6.75, 10.18])


@pytest.fixture(autouse=True)
def cache_dir(tmp_path, monkeypatch):
    """Every test gets its own empty disk cache."""
    monkeypatch.setenv("VBI_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def strip(nu: float, mesh=(40, 4), **kw) -> PlateGeometry:
    """One-span deck 20 x 4 x 0.5 m on end line supports."""
    return PlateGeometry(length=20.0, width=4.0, thickness=0.5, E=30e9, nu=nu,
                         density=2500.0, mesh=mesh, edges="ends", **kw)


def beam_values(g: PlateGeometry):
    """Euler-Bernoulli: EI (N m^2), first frequency (Hz), central-load deflection (m/N)."""
    EI = g.E * g.width * g.thickness**3 / 12.0
    m = g.density * g.width * g.thickness
    f1 = np.pi / (2 * g.length**2) * np.sqrt(EI / m)
    return EI, f1, g.length**3 / (48.0 * EI)


def width_average(values: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoid mean over y of values (..., ny)."""
    return np.trapezoid(values, y, axis=-1) / (y[-1] - y[0])


# ------------------------------------------------------------------ plates
def test_simply_supported_plate_frequencies_and_modal_masses():
    a, b, t, E, nu, rho = 8.0, 5.0, 0.2, 30e9, 0.2, 2400.0
    g = PlateGeometry(a, b, t, E, nu, rho, mesh=(24, 16), edges="all")   # peaks on nodes
    bridge = PlateBridge(g, n_modes=8)
    D = E * t**3 / (12 * (1 - nu**2))
    exact = sorted(np.pi / 2 * (m**2 / a**2 + n**2 / b**2) * np.sqrt(D / (rho * t))
                   for m in range(1, 8) for n in range(1, 8))[:8]
    np.testing.assert_allclose(bridge.frequencies_hz, exact, rtol=1e-2)
    # shapes max-normalised: sin * sin has M_mn = rho t a b / 4
    np.testing.assert_allclose(bridge.modal_mass[:3], rho * t * a * b / 4, rtol=1e-3)


def test_one_span_plate_nu0_equals_beam():
    """nu = 0: cylindrical bending is exact, the plate is the beam."""
    g = strip(nu=0.0)
    bridge = PlateBridge(g, n_modes=1)
    EI, f1, delta = beam_values(g)
    assert bridge.frequencies_hz[0] == pytest.approx(f1, rel=1e-3)
    # central point load, deflection averaged across the midspan section
    # (= deflection under a line load of the same total, by reciprocity)
    y = np.linspace(0, g.width, 41)
    w = bridge.flexibility(np.full_like(y, 10.0), y, [10.0], [1.3])[:, 0]
    assert width_average(w, y) == pytest.approx(delta, rel=2e-3)


def test_one_span_plate_poisson_bounds():
    """nu > 0: free long edges let the deck curl anticlastically, so its
    stiffness lies between the beam's EI and the plate strip's
    D b = EI / (1 - nu^2); a narrow deck (b^2 << L^2) sits near EI."""
    nu = 0.3
    g = strip(nu=nu)
    bridge = PlateBridge(g, n_modes=1)
    EI, f1, delta = beam_values(g)
    f = bridge.frequencies_hz[0]
    assert f1 <= f <= f1 / np.sqrt(1 - nu**2)
    assert f == pytest.approx(f1, rel=5e-3)           # narrow: close to the beam
    y = np.linspace(0, g.width, 41)
    w = width_average(bridge.flexibility(np.full_like(y, 10.0), y, [10.0], [2.0])[:, 0], y)
    assert delta * (1 - nu**2) <= w <= delta


def test_line_load_moment_shear_reaction_vs_beam():
    """Unit line load across the width at midspan of a nu = 0 strip:
    m_x(L/4) = L / (8 b), q_x(L/4) = 1 / (2 b), end reaction 1/2.  The beam
    solution is cubic between loads, so BFS reproduces it almost exactly."""
    g = strip(nu=0.0, mesh=(40, 8))
    bridge = PlateBridge(g, n_modes=2)
    y = np.linspace(0, g.width, 81)
    x = np.full_like(y, 10.0)
    mean = (lambda effect: width_average(bridge.influence(effect, x, y), y))
    L, b = g.length, g.width
    assert mean(Effect("m", "moment", L / 4, 1.0)) == pytest.approx(L / (8 * b), rel=1e-4)
    assert mean(Effect("q", "shear", L / 4 + 0.01, 1.0)) == pytest.approx(1 / (2 * b), rel=1e-3)
    assert mean(Effect("r", "reaction", 0.0, 2.0)) == pytest.approx(0.5, rel=1e-6)


def test_end_reaction_is_statics_exact_for_any_point_load():
    """Two end lines only: R(x=0) = (L - x0) / L for a point load anywhere."""
    g = strip(nu=0.3, mesh=(20, 4))
    bridge = PlateBridge(g, n_modes=2)
    x0 = np.array([0.0, 3.7, 10.0, 16.1, 20.0])
    y0 = np.array([2.0, 0.0, 3.1, 4.0, 1.0])
    R = bridge.influence(Effect("r0", "reaction", 0.3, 2.0), x0, y0)
    np.testing.assert_allclose(R, (g.length - x0) / g.length, atol=1e-9)


def test_reactions_of_all_supports_balance_the_load(asvej_coarse):
    b = asvej_coarse
    x, y = np.array([5.0, 20.0, 27.0]), np.array([1.0, 6.0, 11.0])
    total = sum(b.influence(Effect("r", "reaction", s.x, s.y if s.y is not None else 0.0), x, y)
                for s in b.supports())
    np.testing.assert_allclose(total, 1.0, rtol=1e-7)   # stiff columns: round-off


# --------------------------------------------------------------- statics
@pytest.fixture
def asvej_coarse():
    return build_plate_bridge({"file": "bridges/asvej.toml", "mesh": [45, 8], "n_modes": 40},
                              base_dir=plate.DATA_DIR)


def test_flexibility_is_reciprocal(asvej_coarse):
    rng = np.random.default_rng(3)
    p = rng.uniform([0, 0], [31.28, 12.3], (30, 2))
    s = rng.uniform([0, 0], [31.28, 12.3], (20, 2))
    F_ps = asvej_coarse.flexibility(p[:, 0], p[:, 1], s[:, 0], s[:, 1])
    F_sp = asvej_coarse.flexibility(s[:, 0], s[:, 1], p[:, 0], p[:, 1])
    np.testing.assert_allclose(F_ps, F_sp.T, rtol=1e-9, atol=1e-12 * np.abs(F_ps).max())


def test_deflection_residual_vanishes_with_many_modes(asvej_coarse):
    b = asvej_coarse
    effect = Effect("d", "deflection", 10.0, 3.0)
    x = np.linspace(0, b.length_m, 60)
    y = np.full_like(x, 3.0)
    I = b.influence(effect, x, y)
    res_all = b.residual_influence(effect, x, y)
    b3 = build_plate_bridge({"file": "bridges/asvej.toml", "mesh": [45, 8], "n_modes": 3},
                            base_dir=plate.DATA_DIR)
    res_3 = b3.residual_influence(effect, x, y)
    assert np.abs(res_all).max() < 0.02 * np.abs(I).max()
    assert np.abs(res_all).max() < 0.2 * np.abs(res_3).max()
    np.testing.assert_allclose(I, b.flexibility([10.0], [3.0], x, y)[0], rtol=1e-12)


def test_generalised_eq53_is_exact_for_deflection(asvej_coarse):
    """omega_j^2 (inertia load of mode j) through the influence vector = Phi_j(p)."""
    b = asvej_coarse
    effect = Effect("d", "deflection", 12.0, 4.0)
    general = b._effect_vector(effect) @ (b.fe.M @ b._vecs) * b.omega**2
    np.testing.assert_allclose(general, b.modal_effect(effect), atol=1e-6)


def test_modal_moment_is_the_mode_shapes_own_moment(asvej_coarse):
    """Eq. 53 generalised (inertia loads through the influence surface) equals
    m_x = -D (Phi_xx + nu Phi_yy) of the mode shape itself."""
    b = asvej_coarse
    D, nu = b.geometry.flexural_rigidity, b.geometry.nu
    for x, y in ((10.0, 3.0), (20.336, 6.15), (26.0, 11.0)):
        own = plate_fe.point_functional(b.fe, x, y, [(-D, 2, 0), (-D * nu, 0, 2)]) @ b._vecs
        np.testing.assert_allclose(b.modal_effect(Effect("m", "moment", x, y)), own,
                                   rtol=1e-6, atol=1e-6 * np.abs(own).max())


def test_sign_conventions(asvej_coarse):
    """Sagging at midspan under a load there, hogging over the columns,
    end reaction up, deflection down."""
    b = asvej_coarse
    load = ([10.0], [3.0])
    assert b.influence(Effect("m", "moment", 10.5, 3.0), *load)[0] > 0
    assert b.influence(Effect("m", "moment", 20.336, 3.5), *load)[0] < 0
    assert b.influence(Effect("r", "reaction", 0.0, 3.0), *load)[0] > 0
    assert b.influence(Effect("d", "deflection", 10.0, 3.0), *load)[0] > 0


def test_hermite_evaluation_matches_skfem_probes(asvej_coarse):
    from skfem import Basis, ElementQuadBFS, MeshQuad
    fe = asvej_coarse.fe
    basis = Basis(MeshQuad.init_tensor(fe.xs, fe.ys), ElementQuadBFS(), intorder=6)
    rng = np.random.default_rng(0)
    pts = rng.uniform([0, 0], [31.28, 12.3], (40, 2)).T
    ours = plate_fe.evaluation_matrix(fe, pts[0], pts[1]) @ asvej_coarse._vecs
    np.testing.assert_allclose(ours, basis.probes(pts) @ asvej_coarse._vecs, atol=1e-6)


def test_off_deck_points_give_zero(asvej_coarse):
    b = asvej_coarse
    assert np.all(b.mode_shapes(np.array([-1.0, 32.0]), np.array([5.0, 5.0])) == 0)
    assert np.all(b.flexibility([10.0], [5.0], [-0.5], [5.0]) == 0)


# ------------------------------------------------------------------ Asvej
def test_asvej_first_three_frequencies_match_paper():
    bridge = build_plate_bridge({"file": "bridges/asvej.toml", "n_modes": 3}, base_dir=".")
    np.testing.assert_allclose(bridge.frequencies_hz, PAPER_HZ, rtol=0.03)
    assert bridge.supports_x_m[0] == 0.0 and bridge.supports_x_m[-1] == 31.28
    assert len(bridge.supports_x_m) == 3


def test_asvej_mesh_convergence():
    coarse, fine = (build_plate_bridge({"file": "bridges/asvej.toml", "mesh": m, "n_modes": 6},
                                       base_dir=".").frequencies_hz for m in ([45, 8], [90, 16]))
    np.testing.assert_allclose(coarse, fine, rtol=5e-3)


# ------------------------------------------------------------ cache / input
def test_second_construction_hits_the_disk_cache(cache_dir, monkeypatch):
    cfg = {"file": "bridges/asvej.toml", "mesh": [30, 6], "n_modes": 4}
    first = build_plate_bridge(cfg, base_dir=".")
    assert len(list((cache_dir / "plate").glob("*.npz"))) == 1

    def no_assembly(*_):
        raise AssertionError("re-assembled although cached")
    monkeypatch.setattr(plate_fe, "assemble_plate", no_assembly)
    second = build_plate_bridge(cfg, base_dir=".")
    np.testing.assert_array_equal(first.omega, second.omega)
    more = build_plate_bridge({**cfg, "n_modes": 6}, base_dir=".")   # re-solve, no assembly
    np.testing.assert_allclose(more.omega[:4], first.omega, rtol=1e-9)
    with pytest.raises(AssertionError):                              # other geometry
        build_plate_bridge({**cfg, "thickness": 0.8}, base_dir=".")


def test_corrupt_cache_file_is_rebuilt(cache_dir):
    cfg = {"file": "bridges/asvej.toml", "mesh": [20, 4], "n_modes": 2}
    first = build_plate_bridge(cfg, base_dir=".")
    (path,) = (cache_dir / "plate").glob("*.npz")
    path.write_bytes(b"not a zip file")
    np.testing.assert_array_equal(build_plate_bridge(cfg, base_dir=".").omega, first.omega)


def test_inline_keys_override_the_file():
    b = build_plate_bridge({"file": "bridges/asvej.toml", "mesh": [23, 4], "n_modes": 2,
                            "damping_ratio": [0.01, 0.03]}, base_dir=".")
    assert b.n_modes == 2 and b.geometry.mesh == (23, 4)
    np.testing.assert_array_equal(b.damping_ratio, [0.01, 0.03])


@pytest.mark.parametrize("cfg, word", [
    ({"file": "bridges/asvej.toml", "colour": "red"}, "colour"),
    ({"file": "bridges/asvej.toml", "columns": [{"x": 5, "y": 5, "height": 4, "section": [1, 1],
                                                 "E": 1e9, "shape": "round"}]}, "shape"),
    ({"file": "bridges/asvej.toml", "point_supports": [{"x": 50.0, "y": 1.0}]}, "point_supports"),
    ({"file": "bridges/asvej.toml", "edges": "three"}, "edges"),
    ({"file": "bridges/missing.toml"}, "missing.toml"),
])
def test_bad_input_raises_scenario_error(cfg, word):
    with pytest.raises(ScenarioError, match=word):
        build_plate_bridge(cfg, base_dir=".")


def test_unknown_key_in_bridge_file_names_file_and_line(tmp_path):
    (tmp_path / "b.toml").write_text('length = 10.0\nwidth = 2.0\nwidht = 3.0\n')
    with pytest.raises(ScenarioError, match=r"b\.toml:3: bridge\.widht: unknown key"):
        build_plate_bridge({"file": "b.toml"}, base_dir=tmp_path)


def test_grid_lines_pass_through_supports():
    xs = plate_fe.grid_lines(31.28, 45, [20.336])
    assert xs.size == 46 and np.isclose(xs, 20.336).any()
    assert np.all(np.diff(xs) > 0)


def test_plot_modes_writes_png(tmp_path):
    from vbi_env.bridge.mode_plot import plot_modes
    b = PlateBridge(strip(nu=0.3, mesh=(10, 2), columns=(Column(12.0, 2.0, 4.0, 0.5, 0.5, 30e9, 2500.0),)),
                    n_modes=4)
    out = plot_modes(b, tmp_path / "modes.png", n=4)
    assert out.stat().st_size > 1000


# ------------------------------------------------------------- calibration
def test_calibration_check_prints_the_table(capsys):
    from vbi_env.bridge import calibration
    assert calibration.main(["--check", "--no-convergence"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.strip()[:2].strip().isdigit()]
    assert len(rows) == 10
    errors = np.array([float(r[3]) for r in rows])
    assert np.all(np.abs(errors[:3]) < 3.0)


@pytest.mark.slow
def test_calibration_search_finds_the_shipped_layout():
    from vbi_env.bridge import calibration
    layout = calibration.calibrate(verbose=False)
    shipped = calibration.shipped_config()
    assert layout.n_columns == len(shipped["columns"])
    assert layout.support_x == pytest.approx(shipped["columns"][0]["x"], abs=0.05)
    assert layout.edge_offset == pytest.approx(shipped["columns"][0]["y"], abs=0.05)
