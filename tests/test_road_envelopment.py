"""Tyre envelopment (vbi_env.road.envelopment): the moving average over the
tyre patch against closed-form transfer functions and hand integrals."""
import numpy as np
import pytest
import scipy.integrate

from vbi_env.errors import ScenarioError
from vbi_env.road import Bump, BumpRoad, CSVRoad, EnvelopedRoad, ISO8608Road, RoadProfile, build_road
from vbi_env.road.envelopment import envelop


class SineRoad(RoadProfile):
    """``r = a sin(2 pi x / lam + phase)``, a profile without a closed-form
    antiderivative in the module (exercises the quadrature fallback)."""

    def __init__(self, amplitude_m, wavelength_m, phase=0.3):
        self.a, self.k, self.phase = amplitude_m, 2 * np.pi / wavelength_m, phase

    def height(self, x_m, track):
        return self.a * np.sin(self.k * np.asarray(x_m, float) + self.phase) + 0 * np.asarray(track)

    def slope(self, x_m, track):
        return self.a * self.k * np.cos(self.k * np.asarray(x_m, float) + self.phase) + 0 * np.asarray(track)


def single_wave_iso(wavelength_m: float) -> ISO8608Road:
    """An ISO road of one cosine within 0.01 % of the given wavelength (exact
    antiderivative path)."""
    return ISO8608Road("B", seed=3, n_waves=1, band_cpm=(0.9999 / wavelength_m, 1.0001 / wavelength_m))


def sampled_amplitude(road, x):
    return 0.5 * (road.height(x, 0).max() - road.height(x, 0).min())


@pytest.mark.parametrize("make", [lambda lam: SineRoad(0.01, lam), single_wave_iso],
                         ids=["quadrature", "iso-antiderivative"])
@pytest.mark.parametrize("lam, length", [(0.5, 0.24), (1.0, 0.24), (2.0, 0.5), (0.3, 0.2), (5.0, 1.0),
                                         (0.2, 0.3)])
def test_sine_amplitude_is_scaled_by_the_sinc(make, lam, length):
    raw = make(lam)
    x = np.linspace(0.0, 4 * lam, 4001)                   # 1000 samples per wavelength
    ratio = sampled_amplitude(EnvelopedRoad(raw, length), x) / sampled_amplitude(raw, x)
    u = np.pi * length / lam
    assert ratio == pytest.approx(abs(np.sin(u) / u), rel=1e-2)


def test_long_wave_passes_unchanged():
    """lam = 200 m, L = 0.24 m: attenuation 1 - sinc = (pi L / lam)^2 / 6 = 2.4e-6."""
    raw = single_wave_iso(200.0)
    x = np.linspace(-50.0, 150.0, 2001)
    np.testing.assert_allclose(EnvelopedRoad(raw, 0.24).height(x, 1), raw.height(x, 1),
                               atol=5e-6 * np.abs(raw.height(x, 1)).max())


def test_slope_is_the_derivative_of_the_filtered_height():
    iso = ISO8608Road("C", seed=11)
    bumps = BumpRoad([(2.0, 0.6, 0.03), (9.0, 0.2, -0.01)], base=iso)
    for road in (EnvelopedRoad(iso, 0.24), EnvelopedRoad(bumps, 0.24), EnvelopedRoad(SineRoad(0.01, 0.7), 0.3)):
        x = np.linspace(0.05, 12.0, 700) + 1e-3 * np.pi      # off the kinks of the filtered bumps
        eps = 1e-5
        fd = (road.height(x + eps, 0) - road.height(x - eps, 0)) / (2 * eps)
        np.testing.assert_allclose(road.slope(x, 0), fd, atol=1e-6 * np.abs(fd).max() + 1e-9)


def test_zero_length_gives_the_raw_profile_exactly():
    cfg = {"profile": "iso8608", "class": "B", "seed": 5, "bumps": [{"x": 1.0, "length": 0.5, "height": 0.02}]}
    raw, zero = build_road(cfg, "."), build_road({**cfg, "envelopment_m": 0.0}, ".")
    x = np.linspace(-10, 10, 501)
    assert np.array_equal(raw.height(x, 0), zero.height(x, 0))
    assert np.array_equal(raw.slope(x, 1), zero.slope(x, 1))
    assert isinstance(build_road({**cfg, "envelopment_m": 0.24}, "."), EnvelopedRoad)


def test_bump_filtered_peak_against_a_hand_integral():
    """Half-sine bump a0 sin(pi s / l), patch L < l centred on the crest:
    (1/L) int_{l/2-L/2}^{l/2+L/2} a0 sin(pi s / l) ds = a0 (2 l / (pi L)) sin(pi L / (2 l))."""
    a0, l, L = 0.03, 0.5, 0.24
    road = EnvelopedRoad(BumpRoad([Bump(0.0, l, a0)]), L)
    expected = a0 * 2 * l / (np.pi * L) * np.sin(np.pi * L / (2 * l))
    assert road.height(l / 2, 0) == pytest.approx(expected, rel=1e-12)
    # a patch longer than the bump: the bump's area a0 2 l / pi spread over L
    long = EnvelopedRoad(BumpRoad([Bump(0.0, l, a0)]), 1.0)
    assert long.height(l / 2, 1) == pytest.approx(a0 * 2 * l / np.pi / 1.0, rel=1e-12)


def test_csv_moving_average_and_shrunk_range(tmp_path):
    x = np.array([0.0, 1.0, 1.5, 4.0])
    left, right = np.array([0.0, 0.02, -0.01, 0.0]), np.array([0.01, 0.0, 0.0, 0.03])
    raw = CSVRoad(x, left, right)
    road = EnvelopedRoad(raw, 0.4)
    assert road.x_range_m == pytest.approx((0.2, 3.8))
    pts = np.array([0.2, 0.9, 1.3, 1.5, 2.0, 3.8])
    for track in (0, 1):
        quad = [scipy.integrate.quad(lambda s: raw.height(s, track), p - 0.2, p + 0.2, points=x)[0] / 0.4
                for p in pts]
        np.testing.assert_allclose(road.height(pts, track), quad, rtol=1e-12, atol=1e-15)
    with pytest.raises(ScenarioError, match="envelopment_m"):
        EnvelopedRoad(raw, 5.0)


def test_scenario_key_is_validated():
    for bad in (-0.1, "wide"):
        with pytest.raises(ScenarioError, match="envelopment_m"):
            build_road({"profile": "smooth", "envelopment_m": bad}, ".")
    assert envelop(build_road({}, "."), 0.0).__class__.__name__ == "SmoothRoad"


# ------------------------------------------------ solver grid and the iso path
def test_iso_average_against_quadrature_of_the_raw_road():
    """The sinc-filtered cosine sum against adaptive quadrature of the raw ISO heights."""
    raw = ISO8608Road("C", seed=4)
    road = EnvelopedRoad(raw, 0.24)
    for track in (0, 1):
        for p in (-7.3, 0.0, 3.14, 41.0):
            quad = scipy.integrate.quad(lambda s: raw.height(s, track), p - 0.12, p + 0.12,
                                        limit=200, epsabs=1e-14, epsrel=1e-12)[0] / 0.24
            assert road.height(p, track) == pytest.approx(quad, rel=1e-9, abs=1e-14)


def _grid_roads():
    iso = ISO8608Road("B", seed=7)
    return {"iso": EnvelopedRoad(iso, 0.24),
            "iso+bumps": EnvelopedRoad(BumpRoad([(3.0, 0.5, 0.02), (30.0, 0.1, -0.01)], base=iso), 0.24),
            "bumps": EnvelopedRoad(BumpRoad([(3.0, 0.5, 0.02)]), 0.3),
            "quadrature": EnvelopedRoad(SineRoad(0.01, 0.7), 0.3),
            "quadrature+bumps": EnvelopedRoad(BumpRoad([(3.0, 0.5, 0.02)], base=SineRoad(0.01, 0.7)), 0.3)}


@pytest.mark.parametrize("name", list(_grid_roads()))
@pytest.mark.parametrize("x0_m, dx_m, n", [(-60.0, 0.005, 30000), (1.234, 0.5, 40)],
                         ids=["solver-grid", "coarse-grid"])
def test_sample_grid_equals_height_and_slope(name, x0_m, dx_m, n):
    """``sample_grid`` (the solver's road path) against the wrapper's own pointwise
    height and slope; the coarse grid takes the ISO road's non-kernel branch."""
    road = _grid_roads()[name]
    x = x0_m + dx_m * np.arange(n)
    grid = road.sample_grid(x0_m, dx_m, n)
    for t in (0, 1):
        h, s = road.height(x, t), road.slope(x, t)
        np.testing.assert_allclose(grid.heights_m[t], h, rtol=0, atol=1e-10 * np.abs(h).max())
        np.testing.assert_allclose(grid.slopes[t], s, rtol=0, atol=1e-10 * np.abs(s).max())


def test_enveloped_iso_grid_slope_is_the_window_difference():
    """The kernel's derivative of the filtered sum equals (r(x+L/2) - r(x-L/2)) / L of the raw road."""
    raw = ISO8608Road("B", seed=2)
    L, x0, dx, n = 0.24, -10.0, 0.005, 8000
    grid = EnvelopedRoad(raw, L).sample_grid(x0, dx, n)
    x = x0 + dx * np.arange(n)
    diff = (raw.height(x + L / 2, 1) - raw.height(x - L / 2, 1)) / L
    np.testing.assert_allclose(grid.slopes[1], diff, rtol=0, atol=1e-10 * np.abs(diff).max())


def test_rough_scenario_uses_the_patch():
    from vbi_env import load_scenario
    from .conftest import SCENARIOS

    sc = load_scenario(SCENARIOS / "asvej_beam_rough.toml")
    road = build_road(sc.road, sc.base_dir)
    assert isinstance(road, EnvelopedRoad) and road.length_m == 0.24


@pytest.mark.parametrize("value", ["-0.1", "5.0", "'wide'", "true"])
def test_envelopment_key_message_names_file_and_line(tmp_path, value):
    from vbi_env import load_scenario
    from .conftest import SCENARIOS

    text = (SCENARIOS / "asvej_beam_rough.toml").read_text()
    text = text.replace("envelopment_m = 0.24", f"envelopment_m = {value}")
    text = text.replace('file = "bridges/asvej_beam.toml"', f'file = "{SCENARIOS / "bridges/asvej_beam.toml"}"')
    path = tmp_path / "case.toml"
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("envelopment_m"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}:{line}: road.envelopment_m = {value}: expected a number in [0, 2]"
