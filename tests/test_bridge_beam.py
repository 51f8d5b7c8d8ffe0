"""Beam source vs closed-form Euler-Bernoulli results."""
import numpy as np
import pytest
import scipy.linalg

from vbi_env.bridge import beam
from vbi_env.bridge.base import Effect
from vbi_env.bridge.beam import BeamBridge
from vbi_env.bridge.eigen import scale_to_unit_peak
from vbi_env.errors import ScenarioError

L, EI, M = 25.0, 2.87e9 * 2.9, 2303.0


@pytest.fixture(scope="module")
def ss():
    return BeamBridge([L], EI, M, n_modes=6, use_cache=False)


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """An empty disk cache for one test."""
    monkeypatch.setenv("VBI_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_simply_supported_frequencies_and_modal_mass(ss):
    j = np.arange(1, 7)
    exact = (j * np.pi / L) ** 2 * np.sqrt(EI / M) / (2 * np.pi)
    np.testing.assert_allclose(ss.frequencies_hz, exact, rtol=1e-5)
    assert ss.frequencies_hz[0] == pytest.approx(4.78, abs=0.01)          # Yang & Yau f1
    x = np.linspace(0, L, 11)
    phi = ss.mode_shapes(x)[:, 0]
    np.testing.assert_allclose(phi, np.sin(np.pi * x / L), atol=1e-6)
    assert ss.modal_mass[0] == pytest.approx(M * L / 2, rel=1e-6)
    np.testing.assert_allclose(ss.mode_slopes(x)[:, 0], np.pi / L * np.cos(np.pi * x / L), atol=1e-5)


def test_static_influence_lines_exact(ss):
    a = np.linspace(0.3, L - 0.3, 23)
    p = 9.0
    exact = np.where(a <= p, a * (L - p) * (L**2 - a**2 - (L - p) ** 2),
                     p * (L - a) * (L**2 - p**2 - (L - a) ** 2)) / (6 * EI * L)
    np.testing.assert_allclose(ss.flexibility(np.array([p]), None, a, None)[0], exact, rtol=1e-9)
    m = ss.influence(Effect("m", "moment", p), a)
    np.testing.assert_allclose(m, np.where(a < p, a * (L - p) / L, p * (L - a) / L), atol=1e-9)
    v = ss.influence(Effect("v", "shear", p), a)
    np.testing.assert_allclose(v, np.where(a < p, -a / L, (L - a) / L), atol=1e-9)
    r = ss.influence(Effect("r", "reaction", 0.0), a)
    np.testing.assert_allclose(r, (L - a) / L, atol=1e-9)


def test_two_span_continuous_support_moment_and_frequency():
    l = 15.0
    b = BeamBridge([l, l], EI, M, n_modes=2)
    # equal spans: f1 = simply supported span, f2 from tan(kl) = tanh(kl), kl = 3.9266
    f_ss = np.pi / (2 * l**2) * np.sqrt(EI / M)
    assert b.frequencies_hz[0] == pytest.approx(f_ss, rel=1e-5)
    assert b.frequencies_hz[1] == pytest.approx(3.9266**2 / (2 * np.pi * l**2) * np.sqrt(EI / M), rel=1e-4)
    a = np.array([3.0, 7.5, 12.0])
    got = b.influence(Effect("s", "moment", l), a)
    np.testing.assert_allclose(got, -a * (l**2 - a**2) / (4 * l**2), rtol=1e-9)   # Clapeyron, load in span 1


def test_modal_effect_matches_curvature(ss):
    """Eq. 53 generalised (inertia loads of mode j) equals the exact -EI Phi_j''
    of the sine modes (shape scale and sign read off the computed shape)."""
    p = 10.0
    j = np.arange(1, 7)
    x0 = L / (2 * j)                                   # crest of each sine
    scale = ss.mode_shapes(x0)[np.arange(6), np.arange(6)]
    exact = EI * (j * np.pi / L) ** 2 * np.sin(j * np.pi * p / L) * scale
    np.testing.assert_allclose(ss.modal_effect(Effect("m", "moment", p)), exact, rtol=1e-3, atol=1e-3 * abs(exact).max())


def test_residual_vanishes_with_many_modes():
    few = BeamBridge([L], EI, M, n_modes=3)
    many = BeamBridge([L], EI, M, n_modes=60)
    x = np.linspace(1, L - 1, 9)
    full = few.flexibility(np.array([12.5]), None, x, None)
    r3 = np.abs(few.residual_flexibility(np.array([12.5]), None, x, None)).max()
    r60 = np.abs(many.residual_flexibility(np.array([12.5]), None, x, None)).max()
    assert r3 < 0.02 * np.abs(full).max()          # 3 modes already carry 98 % of the static deflection
    assert r60 < 1e-3 * r3


def test_bad_input():
    with pytest.raises(ScenarioError):
        BeamBridge([0.0], EI, M)
    with pytest.raises(ScenarioError):
        BeamBridge([10.0], -1.0, M)


def dense_inverse_pencil_modes(b: BeamBridge, n_modes: int):
    """Second method: dense LAPACK ``eigh`` of the flexibility-form pencil
    ``U^-T M U^-1 psi = (1 / omega^2) psi`` (``K_ff = U^T U``).  Its absolute
    error ``eps * max(1 / omega^2)`` is relative ``eps`` for the lowest modes
    (the direct dense ``eigh(K, M)`` is only ~1e-8 accurate there)."""
    f = b._mesh.free_dofs
    U = scipy.linalg.cholesky(b._K[np.ix_(f, f)])
    Ui = scipy.linalg.solve_triangular(U, np.eye(f.size))
    mu, psi = scipy.linalg.eigh(Ui.T @ b._M[np.ix_(f, f)] @ Ui)
    order = np.argsort(mu)[::-1][:n_modes]
    full = np.zeros((2 * b._mesh.nodes_m.size, n_modes))
    full[f] = Ui @ psi[:, order]
    return 1.0 / np.sqrt(mu[order]), scale_to_unit_peak(full, slice(0, None, 2))


@pytest.mark.parametrize("spans, n_modes", [([L], 6), ([11.454, 19.826], 3), ([12.0, 18.0, 12.0], 8)])
def test_sparse_shift_invert_modes_match_a_dense_solve(spans, n_modes):
    b = BeamBridge(spans, EI, M, n_modes=n_modes, use_cache=False)
    omega, full = dense_inverse_pencil_modes(b, n_modes)
    np.testing.assert_allclose(b.omega, omega, rtol=1e-10)
    # shapes scaled to max |w| = 1.  A shape is only determined as well as its eigenvalue is separated
    # from the others (sin(angle) <= residual / gap): the tolerance grows with lambda / gap
    lam = omega**2
    gap = np.array([np.min(np.abs(np.delete(lam, j) - lam[j])) if n_modes > 1 else lam[j] for j in range(n_modes)])
    atol = 1e-10 * np.maximum(1.0, lam / gap)
    np.testing.assert_array_less(np.abs(b._modes_full - full).max(axis=0), atol)
    # backward error: the residual is rounding noise of the product |K| |phi| (supported rows carry reactions)
    f = b._mesh.free_dofs
    residual = (b._K @ b._modes_full - (b._M @ b._modes_full) * b.omega**2)[f]
    assert np.abs(residual).max() < 1e-13 * (np.abs(b._K) @ np.abs(b._modes_full))[f].max()


def test_modes_come_from_the_disk_cache(cache_dir, monkeypatch):
    first = BeamBridge([11.454, 19.826], EI, M, n_modes=4)
    assert len(list((cache_dir / "beam").glob("*.npz"))) == 1

    def no_solve(*_):
        raise AssertionError("re-solved although cached")
    monkeypatch.setattr(BeamBridge, "solve_modes", no_solve)
    again = BeamBridge([11.454, 19.826], EI, M, n_modes=3, damping_ratio=0.05)   # fewer modes: a slice
    np.testing.assert_array_equal(again.omega, first.omega[:3])
    np.testing.assert_array_equal(again.mode_shapes(np.array([5.0]))[0], first.mode_shapes(np.array([5.0]))[0, :3])
    with pytest.raises(AssertionError):                                           # other geometry: a miss
        BeamBridge([11.454, 19.826], EI * 1.01, M, n_modes=3)
    with pytest.raises(AssertionError):                                           # more modes than cached
        BeamBridge([11.454, 19.826], EI, M, n_modes=5)


def test_corrupt_beam_cache_file_is_recomputed(cache_dir):
    first = BeamBridge([L], EI, M, n_modes=3)
    (path,) = (cache_dir / "beam").glob("*.npz")
    path.write_bytes(b"not a zip file")
    np.testing.assert_array_equal(BeamBridge([L], EI, M, n_modes=3).omega, first.omega)


def test_element_matrices_are_the_textbook_hermite_element():
    """Przemieniecki's beam element: stiffness ``EI/h^3 [12, 6h, ...]`` and
    consistent mass ``m h / 420 [156, 22h, ...]``; checked on its rigid-body
    modes (no strain energy) and its total mass (``m h`` for a unit translation)."""
    h = 0.7
    k, m = beam.element_matrices(h, EI, M)
    translation, rotation = np.array([1.0, 0.0, 1.0, 0.0]), np.array([0.0, 1.0, h, 1.0])
    np.testing.assert_allclose(k @ translation, 0.0, atol=1e-6 * EI)
    np.testing.assert_allclose(k @ rotation, 0.0, atol=1e-6 * EI)
    assert translation @ m @ translation == pytest.approx(M * h, rel=1e-12)
    assert k[1, 1] == pytest.approx(4 * EI / h) and k[0, 0] == pytest.approx(12 * EI / h**3)
