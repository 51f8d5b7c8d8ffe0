"""Reissner-Mindlin plate (``bridge.plate_theory = "mindlin"``, MITC4) against
closed-form Mindlin and Kirchhoff results for simply supported plates.

Closed form (hard simple support on all edges, Navier modes): with
``w = W sin(m pi x / a) sin(n pi y / b)`` and the rotation in the gradient
direction of amplitude ``B``, ``k^2 = (m pi / a)^2 + (n pi / b)^2``, the plate
equations reduce to::

    [ S k^2    -S k          ] [W]         [rho t      0   ] [W]   [P]
    [ -S k     D k^2 + S     ] [B]  - w^2  [0      rho I   ] [B] = [0]

(``S = k_s G t``, ``k_s = 5/6``, ``I = t^3 / 12``).  Free vibration (P = 0):
Mindlin's frequency equation

    rho t rho I w^4 - [rho t (D k^2 + S) + rho I S k^2] w^2 + D S k^4 = 0,

whose lower root is the flexural frequency.  Static load ``P`` per mode:
``W = P (1 / (D k^4) + 1 / (S k^2))`` and ``B = P / (D k^3)`` (the moments and
shears of the simply supported Mindlin plate are Kirchhoff's).
"""
from __future__ import annotations

import numpy as np
import pytest

from vbi_env.bridge import plate_mindlin
from vbi_env.bridge.base import Effect
from vbi_env.bridge.plate import PlateBridge, PlateGeometry, build_plate_bridge
from vbi_env.errors import ScenarioError

E, NU, RHO = 200e9, 0.3, 7800.0


@pytest.fixture(autouse=True)
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("VBI_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def ss_plate(a, b, t, mesh, theory="mindlin") -> PlateGeometry:
    return PlateGeometry(a, b, t, E, NU, RHO, mesh=mesh, edges="all", plate_theory=theory)


def wavenumber2(a, b, m, n):
    return (m * np.pi / a) ** 2 + (n * np.pi / b) ** 2


def mindlin_hz(g: PlateGeometry, m: int, n: int) -> float:
    """Lower root of Mindlin's frequency equation (module docstring)."""
    D, S, mu = g.flexural_rigidity, plate_mindlin.shear_rigidity(g), g.mass_per_area
    k2, rot = wavenumber2(g.length, g.width, m, n), mu * g.thickness**2 / 12.0
    c2, c1, c0 = mu * rot, -(mu * (D * k2 + S) + rot * S * k2), D * S * k2**2
    lam = (-c1 - np.sqrt(c1**2 - 4.0 * c2 * c0)) / (2.0 * c2)
    return float(np.sqrt(lam) / (2.0 * np.pi))


def kirchhoff_hz(g: PlateGeometry, m: int, n: int) -> float:
    return float(wavenumber2(g.length, g.width, m, n) * np.sqrt(g.flexural_rigidity / g.mass_per_area)
                 / (2.0 * np.pi))


def lowest(fn, g: PlateGeometry, count: int) -> np.ndarray:
    return np.sort([fn(g, m, n) for m in range(1, 7) for n in range(1, 7)])[:count]


def test_frequency_equation_reproduces_the_published_mindlin_values():
    """Square plate, t/a = 0.1, nu = 0.3, k = 5/6: omega t sqrt(rho/G) = 0.0930, 0.2219, 0.3406
    for modes (1,1), (1,2), (2,2) (the Mindlin values tabulated by Hashemi & Arsanjani 2005
    and Liew et al. 1995; 3-D elasticity gives 0.0932, 0.2226, 0.3421)."""
    g = ss_plate(1.0, 1.0, 0.1, (2, 2))
    scale = 2.0 * np.pi * g.thickness * np.sqrt(RHO / (E / (2 * (1 + NU))))
    got = [scale * mindlin_hz(g, m, n) for m, n in ((1, 1), (1, 2), (2, 2))]
    np.testing.assert_allclose(got, [0.0930, 0.2219, 0.3406], atol=6e-5)


@pytest.mark.parametrize("a, b, t_over_a", [(1.0, 1.0, 0.1), (1.0, 1.0, 0.2), (1.0, 1.5, 0.1)])
def test_thick_plate_frequencies_match_mindlin_closed_form(a, b, t_over_a):
    g = ss_plate(a, b, t_over_a * a, (40, int(40 * b / a)))
    fe = PlateBridge(g, n_modes=6).frequencies_hz
    np.testing.assert_allclose(fe, lowest(mindlin_hz, g, 6), rtol=1e-2)
    # and the thick plate is clearly not Kirchhoff's: shear matters here
    assert fe[0] < 0.985 * lowest(kirchhoff_hz, g, 1)[0]


@pytest.mark.parametrize("t_over_a", [0.001, 0.003, 0.01])
def test_thin_limit_is_kirchhoff_without_locking(t_over_a):
    g = ss_plate(1.0, 1.0, t_over_a, (40, 40))
    fe = PlateBridge(g, n_modes=4).frequencies_hz
    np.testing.assert_allclose(fe, lowest(kirchhoff_hz, g, 4), rtol=5e-3)


def navier(g: PlateGeometry, x: float, y: float, q_pa: float, terms: int = 199, shear: bool = True):
    """Closed-form uniform-load response (deflection m, m_x N m/m, q_x N/m) of the
    simply supported Mindlin plate at (x, y), odd-term Navier series
    (``shear = False``: the Kirchhoff deflection)."""
    a, b, D, S = g.length, g.width, g.flexural_rigidity, plate_mindlin.shear_rigidity(g)
    m, n = np.meshgrid(np.arange(1, terms + 1, 2), np.arange(1, terms + 1, 2), indexing="ij")
    ax, ay = m * np.pi / a, n * np.pi / b
    k2 = ax**2 + ay**2
    load = 16.0 * q_pa / (np.pi**2 * m * n)
    w = load * (1.0 / (D * k2**2) + shear / (S * k2))
    sx, sy, cx = np.sin(ax * x), np.sin(ay * y), np.cos(ax * x)
    m_x = load / k2**2 * (ax**2 + NU * ay**2) * sx * sy          # = -D (beta_x,x + nu beta_y,y)
    q_x = load / k2 * ax * cx * sy
    return float(np.sum(w * sx * sy)), float(np.sum(m_x)), float(np.sum(q_x))


@pytest.mark.parametrize("t_over_a", [0.2, 0.001])
def test_uniform_load_matches_navier_series(t_over_a):
    g = ss_plate(1.0, 1.0, t_over_a, (32, 32))
    bridge = PlateBridge(g, n_modes=2)
    q_pa = 1.0e4
    ones_w = np.zeros(bridge.fe.n_dofs)
    ones_w[bridge.fe.node_dofs[..., plate_mindlin.W].ravel()] = 1.0
    load = q_pa * (bridge.fe.M @ ones_w) / g.mass_per_area       # consistent load  q int N_i
    w_c, m_c, _ = navier(g, 0.5, 0.5, q_pa)
    _, _, q_q = navier(g, 0.25 + 1 / 64, 0.5, q_pa)              # element middle in x
    got = {kind: bridge._effect_vector(Effect(kind, kind, x, 0.5)) @ load
           for kind, x in (("deflection", 0.5), ("moment", 0.5), ("shear", 0.25 + 1 / 64))}
    assert got["deflection"] == pytest.approx(w_c, rel=2e-3)
    assert got["moment"] == pytest.approx(m_c, rel=2e-3)
    assert got["shear"] == pytest.approx(q_q, rel=5e-3)
    if t_over_a > 0.1:      # shear deflection is a visible share here (21 %)
        assert w_c > 1.15 * navier(g, 0.5, 0.5, q_pa, shear=False)[0]


# ------------------------------------------------- columns, supports, input
ASVEJ = {"file": "bridges/asvej.toml", "n_modes": 4}


def test_thin_two_span_deck_matches_the_kirchhoff_element():
    """Asvej plan (end lines + two point supports where the columns stand) with a
    5 cm deck: MITC4 and BFS agree, so line and point supports act alike in both
    theories.  (Elastic columns are point springs, mesh dependent in both: see
    README "Thick-plate (Mindlin) deck".)"""
    thin = {**ASVEJ, "thickness": 0.05, "columns": [],
            "point_supports": [{"x": 20.336, "y": 3.088}, {"x": 20.336, "y": 9.212}]}
    kirchhoff = build_plate_bridge({**thin, "mesh": [45, 8]}, base_dir=".")
    mindlin = build_plate_bridge({**thin, "mesh": [180, 32], "plate_theory": "mindlin"}, base_dir=".")
    np.testing.assert_allclose(mindlin.frequencies_hz, kirchhoff.frequencies_hz, rtol=2e-3)


def test_reactions_balance_a_point_load_on_the_mindlin_deck():
    bridge = build_plate_bridge({**ASVEJ, "mesh": [60, 12], "plate_theory": "mindlin"}, base_dir=".")
    x, y = np.array([5.0, 15.0, 27.0]), np.array([2.0, 6.15, 11.0])
    total = sum(bridge.influence(Effect("r", "reaction", s.x, s.y if s.y is not None else 6.15), x, y)
                for s in bridge.supports())
    np.testing.assert_allclose(total, 1.0, rtol=1e-9)
    assert bridge.describe()["plate_theory"] == "mindlin"


def test_mindlin_model_is_cached_apart_from_kirchhoff(cache_dir):
    cfg = {**ASVEJ, "mesh": [30, 6]}
    first = build_plate_bridge({**cfg, "plate_theory": "mindlin"}, base_dir=".")
    build_plate_bridge(cfg, base_dir=".")
    assert len(list((cache_dir / "plate").glob("*.npz"))) == 2
    again = build_plate_bridge({**cfg, "plate_theory": "mindlin"}, base_dir=".")
    np.testing.assert_array_equal(again.omega, first.omega)
    np.testing.assert_array_equal(again.mode_shapes(10.0, 3.0), first.mode_shapes(10.0, 3.0))


@pytest.mark.parametrize("value", ["'reissner'", "'Mindlin'", "1"])
def test_plate_theory_must_be_one_of_the_two(tmp_path, value):
    """Through the scenario loader: the one validation message with file and line."""
    from vbi_env import load_scenario
    from .conftest import SCENARIOS

    text = (SCENARIOS / "asvej_scania.toml").read_text()
    bridge_file = 'file = "bridges/asvej.toml"'
    assert bridge_file in text
    text = text.replace(bridge_file, f'file = "{SCENARIOS / "bridges/asvej.toml"}"\nplate_theory = {value}')
    path = tmp_path / "case.toml"
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("plate_theory"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value) == (f"{path}:{line}: bridge.plate_theory = {value}: "
                              "expected one of 'kirchhoff', 'mindlin'")
    with pytest.raises(ScenarioError, match="plate_theory"):
        build_plate_bridge({**ASVEJ, "plate_theory": "reissner"}, base_dir=".")


def test_flexibility_is_reciprocal_and_equals_the_deflection_influence():
    """Two routes to the static deflection (unit loads through ``flexibility``,
    the effect vector through ``influence``) and Maxwell's reciprocity."""
    bridge = build_plate_bridge({**ASVEJ, "mesh": [60, 12], "plate_theory": "mindlin"}, base_dir=".")
    x, y = np.array([4.0, 12.5, 26.0]), np.array([3.0, 6.15, 10.0])
    flex = bridge.flexibility(x, y, x, y)
    np.testing.assert_allclose(flex, flex.T, rtol=1e-9)
    by_effect = [bridge.influence(Effect("d", "deflection", xi, yi), x, y) for xi, yi in zip(x, y)]
    np.testing.assert_allclose(flex, np.array(by_effect), rtol=1e-9)
    assert np.all(np.diag(flex) > 0)
