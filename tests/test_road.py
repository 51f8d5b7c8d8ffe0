"""Road profiles (model-spec section 3): bumps, ISO 8608, CSV, build_road."""
import pathlib

import numpy as np
import pytest
import scipy.signal

from vbi_env.errors import ScenarioError
from vbi_env.road import (Bump, BumpRoad, CSVRoad, ISO8608Road, RoadProfile, SmoothRoad, build_road)
from vbi_env.road.iso8608 import CLASS_GD_N0_M3, evaluate_cosine_sum, isotropic_coherence


# --------------------------------------------------------------------------- smooth / bumps
def test_smooth_is_zero_and_broadcasts():
    road = SmoothRoad()
    x = np.linspace(-10, 10, 7)
    assert np.all(road.height(x, 0) == 0) and np.all(road.slope(x, 1) == 0)
    assert road.height(x[:, None], np.array([0, 1])).shape == (7, 2)
    with pytest.raises(ValueError):
        road.height(x, 2)


def test_bump_height_and_spec_slope():
    s1, length, a0 = 2.0, 1.5, 0.03
    road = BumpRoad([Bump(s1, length, a0)])
    x = np.linspace(s1 + 1e-6, s1 + length - 1e-6, 101)
    s2 = s1 + length
    np.testing.assert_allclose(road.height(x, 0), a0 * np.sin(np.pi * (s2 - x) / length), atol=1e-15)
    np.testing.assert_allclose(road.slope(x, 1), -a0 * np.pi / length * np.cos(np.pi * (s2 - x) / length),
                               atol=1e-15)
    assert road.height(s1 + length / 2, 0) == pytest.approx(a0)
    outside = np.array([-5.0, s1, s2, 10.0])
    assert np.all(road.height(outside, 0) == 0) and np.all(road.slope(outside, 0) == 0)


def test_bump_slope_matches_finite_difference():
    road = BumpRoad([(0.0, 1.0, 0.02), (30.0, 0.5, -0.01)])  # entry joint and exit dip
    x = np.concatenate([np.linspace(0.01, 0.99, 50), np.linspace(30.01, 30.49, 50)])
    eps = 1e-6
    fd = (road.height(x + eps, 0) - road.height(x - eps, 0)) / (2 * eps)
    np.testing.assert_allclose(road.slope(x, 0), fd, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(road.height(x, 0), road.height(x, 1))  # same on both tracks


def test_bumps_add_on_a_base_profile():
    base = ISO8608Road("A", seed=1)
    road = BumpRoad([Bump(5.0, 1.0, 0.02)], base=base)
    x = np.linspace(0, 10, 41)
    for t in (0, 1):
        np.testing.assert_allclose(road.height(x, t) - base.height(x, t), Bump(5.0, 1.0, 0.02).height(x),
                                   atol=1e-15)
        np.testing.assert_allclose(road.slope(x, t) - base.slope(x, t), Bump(5.0, 1.0, 0.02).slope(x),
                                   atol=1e-15)


def test_bump_rejects_bad_length():
    with pytest.raises(ScenarioError):
        Bump(0.0, 0.0, 0.01)


# --------------------------------------------------------------------------- ISO 8608
def _band_power(x, dx, n_lo, n_hi, nperseg):
    f, p = scipy.signal.welch(x, fs=1.0 / dx, nperseg=nperseg)
    band = (f >= n_lo) & (f < n_hi)
    return p[band].sum() * (f[1] - f[0])


@pytest.mark.parametrize("road_class", ["B", "D"])
def test_iso_psd_matches_target_per_octave(road_class):
    road = ISO8608Road(road_class, seed=11, tracks="identical", n_waves=400)
    dx = 0.04
    x = np.arange(2**17) * dx                                   # 5.2 km
    r = road.height(x, 0)
    gd = CLASS_GD_N0_M3[road_class]
    for n_lo in (0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.0):  # octaves inside the band
        target = gd * 0.1**2 * (1 / n_lo - 1 / (2 * n_lo))      # integral of G_d(n0) (n/n0)^-2
        assert _band_power(r, dx, n_lo, 2 * n_lo, 2**14) == pytest.approx(target, rel=0.2)


def test_iso_psd_slope_is_minus_two():
    """Fit log(band-averaged PSD) against log(n) over half-octave bands: exponent -2."""
    road = ISO8608Road("C", seed=3, tracks="identical", n_waves=400)
    dx = 0.04
    r = road.height(np.arange(2**16) * dx, 1)
    edges = 0.04 * 2.0 ** (np.arange(15) / 2)                       # 0.04 .. 5.1 cycles/m
    mean_psd = [_band_power(r, dx, lo, hi, 2**13) / (hi - lo) for lo, hi in zip(edges[:-1], edges[1:])]
    centres = np.sqrt(edges[:-1] * edges[1:])
    exponent = np.polyfit(np.log(centres), np.log(mean_psd), 1)[0]
    assert exponent == pytest.approx(-2.0, abs=0.1)


def test_iso_classes_scale_by_factor_two_in_height():
    x = np.linspace(-50, 200, 3001)
    b = ISO8608Road("B", seed=5).height(x, 0)
    c = ISO8608Road("C", seed=5).height(x, 0)
    np.testing.assert_allclose(c, 2.0 * b, atol=1e-14)  # G_d x 4 per class, same phases


def test_iso_reproducible_by_seed():
    x = np.linspace(-100, 100, 1001)
    a, b = ISO8608Road("B", seed=42), ISO8608Road("B", seed=42)
    np.testing.assert_array_equal(a.height(x, 0), b.height(x, 0))
    np.testing.assert_array_equal(a.slope(x, 1), b.slope(x, 1))
    assert not np.allclose(a.height(x, 0), ISO8608Road("B", seed=43).height(x, 0))
    # pinned values: numpy.random.default_rng (PCG64) is platform independent
    assert a.height(10.0, 0) == pytest.approx(0.01109007969605373, rel=1e-9)


def test_iso_fast_evaluation_matches_direct_sum():
    road = ISO8608Road("C", seed=9, n_waves=150)
    rng = np.random.default_rng(0)
    for x in (np.arange(20000) * 0.01 - 100.0,             # dense grid: Taylor path
              rng.uniform(-3000.0, 3000.0, 500),             # scattered: direct path
              np.array([0.0, 1e4 + 0.123])):
        phase = np.multiply.outer(x, 2 * np.pi * road.frequencies_cpm)
        for t in (0, 1):
            c = road.coefficients[t]
            h = np.cos(phase) @ c.real - np.sin(phase) @ c.imag
            s = -(np.sin(phase) @ (c.real * 2 * np.pi * road.frequencies_cpm)
                  + np.cos(phase) @ (c.imag * 2 * np.pi * road.frequencies_cpm))
            np.testing.assert_allclose(road.height(x, t), h, atol=1e-11 * np.abs(h).max())
            np.testing.assert_allclose(road.slope(x, t), s, atol=1e-9 * np.abs(s).max())


def test_iso_slope_matches_finite_difference():
    road = ISO8608Road("B", seed=2)
    x = np.linspace(-20, 20, 2001)
    eps = 1e-5
    fd = (road.height(x + eps, 0) - road.height(x - eps, 0)) / (2 * eps)
    np.testing.assert_allclose(road.slope(x, 0), fd, atol=1e-6 * np.abs(fd).max())


def test_iso_evaluation_shape_and_speed():
    import time

    road = ISO8608Road("B", seed=0)
    x = np.arange(100_000) * 0.01
    road.height(x[:100], 0)
    t0 = time.perf_counter()
    r = road.height(x, 0)
    elapsed = time.perf_counter() - t0
    assert r.shape == x.shape
    assert elapsed < 2.0  # tens of ms on one core; generous for loaded CI machines
    omega = 2 * np.pi * road.frequencies_cpm
    assert evaluate_cosine_sum(x.reshape(100, 1000), omega, road.coefficients[0]).shape == (100, 1000)


def _band_correlation(road, n_centres, dx=0.1, n=2**16, nperseg=2**12):
    """Band-averaged normalised co-spectrum of the two tracks (one realisation)."""
    x = np.arange(n) * dx
    left, right = road.height(x, 0), road.height(x, 1)
    f, p_l = scipy.signal.welch(left, fs=1 / dx, nperseg=nperseg)
    _, p_r = scipy.signal.welch(right, fs=1 / dx, nperseg=nperseg)
    _, c_lr = scipy.signal.csd(left, right, fs=1 / dx, nperseg=nperseg)
    out = []
    for nc in n_centres:
        band = (f > nc / 1.25) & (f < nc * 1.25)
        out.append((f[band], c_lr[band].real.sum() / np.sqrt(p_l[band].sum() * p_r[band].sum())))
    return out


def test_iso_tracks_identical_and_independent():
    x = np.linspace(-50, 150, 4001)
    same = ISO8608Road("B", seed=4, tracks="identical")
    np.testing.assert_array_equal(same.height(x, 0), same.height(x, 1))
    indep = ISO8608Road("C", seed=4, tracks="independent", n_waves=1500, band_cpm=(0.01, 2.0))
    for _, rho in _band_correlation(indep, (0.03, 0.06, 0.1, 0.2, 0.4, 1.0)):
        assert abs(rho) < 0.15


def test_iso_coherent_tracks_follow_the_isotropic_coherence():
    road = ISO8608Road("C", seed=8, tracks="coherent", n_waves=1500, band_cpm=(0.01, 2.0), track_spacing_m=1.8)
    for f, rho in _band_correlation(road, (0.03, 0.06, 0.1, 0.2, 0.4, 1.0)):
        g = road.psd(f)
        expected = (isotropic_coherence(f, 1.8) * g).sum() / g.sum()
        assert rho == pytest.approx(expected, abs=0.12)


def test_isotropic_coherence_limits():
    assert isotropic_coherence(0.0, 1.8) == 1.0
    assert isotropic_coherence(1e-5, 1.8) == pytest.approx(1.0, abs=1e-6)
    assert isotropic_coherence(5.0, 1.8) < 1e-10
    assert np.all(np.diff(isotropic_coherence(np.geomspace(0.01, 10, 50), 1.8)) < 0)


@pytest.mark.parametrize("kw", [dict(road_class="Z"), dict(tracks="both"), dict(n_waves=0), dict(seed=-1),
                                dict(band_cpm=(1.0, 0.5))])
def test_iso_bad_arguments(kw):
    with pytest.raises(ScenarioError):
        ISO8608Road(**kw)


# --------------------------------------------------------------------------- CSV
def _write(path: pathlib.Path, text: str) -> pathlib.Path:
    path.write_text(text)
    return path


def test_csv_round_trip_and_interpolation(tmp_path):
    x = np.array([-10.0, -2.5, 0.0, 4.0, 31.28, 60.0])
    left = np.array([0.0, 0.004, -0.002, 0.001, 0.0, 0.003])
    right = np.array([0.001, 0.0, 0.002, -0.003, 0.0, 0.0])
    CSVRoad(x, left, right).to_file(tmp_path / "p.csv")
    road = CSVRoad.from_file(tmp_path / "p.csv")
    assert isinstance(road, RoadProfile)
    assert road.x_range_m == (-10.0, 60.0)
    np.testing.assert_array_equal(road.height(x, 0), left)
    np.testing.assert_array_equal(road.height(x, 1), right)
    mid = 0.5 * (x[:-1] + x[1:])
    np.testing.assert_allclose(road.height(mid, 1), 0.5 * (right[:-1] + right[1:]))
    seg = np.diff(left) / np.diff(x)
    np.testing.assert_allclose(road.slope(mid, 0), seg)
    np.testing.assert_allclose(road.slope(x[:-1], 0), seg)      # at a station: the segment to its right
    assert road.slope(x[-1], 0) == pytest.approx(seg[-1])
    assert road.slope(-20.0, 0) == 0.0 and road.height(-20.0, 0) == left[0]


def test_csv_slope_is_exact_slope_of_interpolant(tmp_path):
    x = np.linspace(0, 10, 11)
    road = CSVRoad(x, np.sin(x), np.cos(x))
    xs = np.linspace(0.05, 9.95, 200)
    xs = xs[np.abs(xs - np.round(xs)) > 1e-3]
    eps = 1e-7
    fd = (road.height(xs + eps, 1) - road.height(xs - eps, 1)) / (2 * eps)
    np.testing.assert_allclose(road.slope(xs, 1), fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("text, match", [
    ("x,left,right\n0,0,0\n1,0,0\n", "header"),
    ("x,r_left,r_right\n0,0,0\n", "at least 2"),
    ("x,r_left,r_right\n0,0,0\n2,0,0\n1,0,0\n", "increasing"),
    ("x,r_left,r_right\n0,0,0\n1,0,0\n1,0,0\n", "increasing"),
    ("x,r_left,r_right\n0,0,0\n1,abc,0\n", "line 3"),
    ("x,r_left,r_right\n0,0,0\n1,0\n", "line 3"),
    ("x,r_left,r_right\n0,0,0\n1,nan,0\n", "non-finite"),
])
def test_csv_errors(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match):
        CSVRoad.from_file(_write(tmp_path / "bad.csv", text))


def test_csv_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        CSVRoad.from_file(tmp_path / "nope.csv")


# --------------------------------------------------------------------------- build_road
def test_build_road_variants(tmp_path):
    assert isinstance(build_road({"profile": "smooth", "approach_length": 50.0}, tmp_path), SmoothRoad)
    assert isinstance(build_road({}, tmp_path), SmoothRoad)
    iso = build_road({"profile": "iso8608", "class": "C", "seed": 7, "tracks": "independent", "n_waves": 50},
                     tmp_path)
    assert isinstance(iso, ISO8608Road) and iso.n_waves == 50 and iso.tracks == "independent"
    np.testing.assert_array_equal(iso.height([1.0, 2.0], 0), ISO8608Road("C", 7, "independent", 50).height([1.0, 2.0], 0))
    _write(tmp_path / "prof.csv", "x,r_left,r_right\n-60,0,0\n100,0.01,0.02\n")
    csv_road = build_road({"profile": "csv", "file": "prof.csv"}, tmp_path)
    assert isinstance(csv_road, CSVRoad) and csv_road.x_range_m == (-60.0, 100.0)
    bumped = build_road({"profile": "csv", "file": "prof.csv",
                         "bumps": [{"x": 0.0, "length": 1.0, "height": 0.02},
                                   {"x": 31.28, "length": 1.0, "height": 0.02}]}, tmp_path)
    assert isinstance(bumped, BumpRoad) and len(bumped.bumps) == 2 and bumped.x_range_m == (-60.0, 100.0)
    assert bumped.height(0.5, 0) == pytest.approx(0.02 + csv_road.height(0.5, 0))


@pytest.mark.parametrize("cfg, key", [
    ({"profile": "smooth", "colour": "grey"}, "road.colour"),
    ({"profile": "gravel"}, "road.profile"),
    ({"profile": "iso8608", "class": "Q"}, "road.class"),
    ({"profile": "iso8608"}, "road.class"),
    ({"profile": "iso8608", "class": "B", "tracks": "both"}, "road.tracks"),
    ({"profile": "iso8608", "class": "B", "seed": 1.5}, "road.seed"),
    ({"profile": "iso8608", "class": "B", "file": "x.csv"}, "road.file"),
    ({"profile": "smooth", "class": "B"}, "road.class"),
    ({"profile": "csv"}, "road.file"),
    ({"bumps": [{"x": 0.0, "length": 1.0}]}, "road.bumps.0.height"),
    ({"bumps": [{"x": 0.0, "length": -1.0, "height": 0.01}]}, "road.bumps.0.length"),
    ({"bumps": [{"x": 0.0, "length": 1.0, "height": 0.01, "width": 3}]}, "road.bumps.0.width"),
])
def test_build_road_errors_name_the_key(tmp_path, cfg, key):
    with pytest.raises(ScenarioError, match=key.replace("[", r"\[").replace("]", r"\]")):
        build_road(cfg, tmp_path)


def test_build_road_missing_csv(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        build_road({"profile": "csv", "file": "missing.csv"}, tmp_path)
