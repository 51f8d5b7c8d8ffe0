"""Random road roughness after ISO 8608: a random-phase sum of cosines.

Displacement PSD (one-sided, m^3 = m^2 per cycle/m)::

    G_d(n) = G_d(n0) (n / n0)^-2,   n0 = 0.1 cycles/m,

with the class geometric means ``G_d(n0)`` = A 16, B 64, C 256, D 1024, E 4096,
F 16384, G 65536, H 262144 (x 1e-6 m^3).

Synthesis
---------
The band ``[n_min, n_max]`` (default 0.01..10 cycles/m) is cut into
``n_waves`` bins of equal width on a log scale; bin ``k`` holds one wave at a
random (log-uniform) frequency ``n_k`` inside it, with the amplitude that gives
the bin's exact variance::

    A_k^2 / 2 = integral of G_d over bin k = G_d(n0) n0^2 (1/n_lo - 1/n_hi).

Jittered frequencies make the profile non-periodic; the bin integrals make the
variance in every band exact whatever the jitter.  A track is

    r_t(x) = sum_k A_k [ sqrt(gamma_k) cos(2 pi n_k x + phi_k)
                        + sqrt(1 - gamma_k) cos(2 pi n_k x + psi_tk) ],

with a common phase ``phi_k`` and an independent phase ``psi_tk`` per track,
all uniform on [0, 2 pi).  The two tracks then have the same PSD (exactly per
band for gamma = 0 or 1, in expectation otherwise) and the coherence
(normalised cross-spectrum) ``gamma(n)``:

* ``tracks = "identical"``: gamma = 1 (both tracks the same profile);
* ``tracks = "independent"``: gamma = 0;
* ``tracks = "coherent"`` (default): the coherence of an isotropic road surface
  with waviness 2 (Dodds & Robson 1973, Robson 1979) at track spacing ``B``::

      gamma(n) = 2 pi n B K_1(2 pi n B)     (K_1: modified Bessel function)

  which tends to 1 for long waves (n B << 1) and to 0 for short ones; for
  B = 1.8 m it is 0.98 at 0.01, 0.55 at 0.1, 0.09 at 0.3 and 5e-5 at 1 cycle/m.

Reproducibility: the random numbers come from ``numpy.random.default_rng(seed)``
(PCG64, platform independent), always drawn in the same order (frequency
jitter, common phases, track-0 phases, track-1 phases) whatever ``tracks`` is.

Evaluation
----------
``r_t(x) = Re sum_k c_tk exp(i w_k x)`` (``w_k = 2 pi n_k``) is evaluated
exactly (to round-off) at arbitrary points by a local Taylor expansion about
nodes ``X_j = j H``, ``H = 2 pi / max(w)``: with ``x = X_j + h s``, ``h = H/2``,
``|s| <= 1``::

    r(x) = sum_p Re(D_jp) s^p,   D_jp = sum_k c_k e^{i w_k X_j} (i w_k h)^p / p!,

``|w_k h| <= pi`` so 32 terms reach round-off.  The node sums are one matrix
product per group of nodes (``e^{i w X}`` built by angle addition), so the cost
per point is O(terms) instead of O(n_waves): 1e5 points on a 1 cm grid take a
few tens of milliseconds (single BLAS thread), about ten times less than the
plain sum, which is still used for scattered points (fewer than one point per
two nodes).  The slope is the exact derivative of the same series.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.special

from ..validation import Where, choice, integer, number, numbers
from .base import RoadProfile
from .profiles import per_track

N0_CYCLES_PER_M = 0.1
"""Reference spatial frequency n0 (cycles/m)."""

CLASS_GD_N0_M3 = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}
"""ISO 8608 class -> geometric mean G_d(n0) (m^3): A 16e-6, B 64e-6, ... H 262144e-6."""

TRACK_MODES = ("identical", "independent", "coherent")

_N_TERMS = 32          # Taylor terms for |w h| <= pi: pi^32 / 32! ~ 3e-20
_BLOCK = 32            # nodes per block of the node sums
_GROUP = 64            # blocks per matrix product (bounds memory for scattered points)
_CHUNK = 1 << 15       # points per evaluation chunk


def displacement_psd(n_cpm, gd_n0_m3: float) -> np.ndarray:
    """ISO 8608 displacement PSD ``G_d(n) = G_d(n0) (n/n0)^-2`` (m^3) at ``n`` (cycles/m)."""
    return gd_n0_m3 * (np.asarray(n_cpm, dtype=float) / N0_CYCLES_PER_M) ** -2


def band_variance(n_lo_cpm, n_hi_cpm, gd_n0_m3: float) -> np.ndarray:
    """Exact integral of ``G_d`` from ``n_lo`` to ``n_hi`` (m^2)."""
    return gd_n0_m3 * N0_CYCLES_PER_M**2 * (1.0 / np.asarray(n_lo_cpm) - 1.0 / np.asarray(n_hi_cpm))


def isotropic_coherence(n_cpm, spacing_m: float) -> np.ndarray:
    """Coherence ``gamma(n) = 2 pi n B K_1(2 pi n B)`` of two tracks ``B`` apart on an
    isotropic surface with PSD ~ n^-2 (1 at B = 0)."""
    arg = 2.0 * np.pi * np.asarray(n_cpm, dtype=float) * spacing_m
    safe = np.where(arg > 0.0, arg, 1.0)
    return np.where(arg > 0.0, safe * scipy.special.k1(safe), 1.0)


def _taylor_weights(coef: np.ndarray, omega: np.ndarray, h: float) -> np.ndarray:
    """W[k, p] = c_k (i w_k h)^p / p!   (n_waves, _N_TERMS)."""
    p = np.arange(_N_TERMS)
    inv_fact = 1.0 / np.array([math.factorial(int(i)) for i in p], dtype=float)
    return coef[:, None] * (1j * omega[:, None] * h) ** p * inv_fact


def _node_sums(block_index: np.ndarray, omega: np.ndarray, W: np.ndarray, H: float) -> np.ndarray:
    """Re D at every node of the given blocks, shape (n_terms, n_blocks * _BLOCK).

    Block ``b`` covers nodes ``j = b*_BLOCK + r``, ``r = 0.._BLOCK-1`` (column
    ``i*_BLOCK + r`` for the i-th block given); ``e^{i w j H} = e^{i w b _BLOCK H}
    e^{i w r H}`` (angle addition), so each group of blocks is one matrix product.
    """
    within = np.exp(1j * np.multiply.outer(np.arange(_BLOCK) * H, omega))          # (R, N)
    out = np.empty((W.shape[1], block_index.size, _BLOCK))
    for lo in range(0, block_index.size, _GROUP):
        blocks = block_index[lo:lo + _GROUP]
        start = np.exp(1j * np.multiply.outer(omega, blocks * (_BLOCK * H)))       # (N, B)
        scaled = (start[:, :, None] * W[:, None, :]).reshape(omega.size, -1)       # (N, B*P)
        D = (within @ scaled).real.reshape(_BLOCK, blocks.size, W.shape[1])       # (R, B, P)
        out[:, lo:lo + blocks.size, :] = D.transpose(2, 1, 0)
    return out.reshape(W.shape[1], -1)


def _direct_sum(x: np.ndarray, omega: np.ndarray, coef: np.ndarray, derivative: bool) -> np.ndarray:
    """Plain ``sum_k |c_k| cos(w_k x + arg c_k)`` (or its derivative), O(n * n_waves)."""
    out = np.empty(x.size)
    amp, arg = np.abs(coef), np.angle(coef)
    step = max(1, (1 << 20) // omega.size)
    for lo in range(0, x.size, step):
        phase = np.multiply.outer(x[lo:lo + step], omega) + arg
        out[lo:lo + step] = -np.sin(phase) @ (amp * omega) if derivative else np.cos(phase) @ amp
    return out


def _horner(D: np.ndarray, s: np.ndarray) -> np.ndarray:
    """sum_p D[p] s^p for D (n_terms, n)."""
    acc = D[-1].copy()
    for row in D[-2::-1]:
        acc *= s
        acc += row
    return acc


def evaluate_cosine_sum(x_m, omega, coef, derivative: bool = False) -> np.ndarray:
    """``Re sum_k coef_k exp(i omega_k x)`` (or its x-derivative) at 1-D ``x_m``.

    ``omega`` (rad/m) and ``coef`` (complex) are 1-D of equal length.  Exact to
    round-off for any x; see the module docstring for the method.
    """
    x_all = np.asarray(x_m, dtype=float).ravel()
    omega = np.asarray(omega, dtype=float)
    out = np.zeros(x_all.shape)
    if x_all.size == 0 or omega.size == 0:
        return out
    H = 2.0 * np.pi / omega.max()  # |w| h <= pi with h = H/2
    h = 0.5 * H
    coef = np.asarray(coef, dtype=complex)
    W = _taylor_weights(coef, omega, h)
    if derivative:  # d/dx sum_p D_p s^p = sum_p p D_p s^(p-1) / h
        W = (W * np.arange(_N_TERMS))[:, 1:] / h
    order = np.argsort(x_all, kind="stable")  # chunks of neighbouring points share their nodes
    x_sorted = x_all[order]
    result = np.empty(x_all.size)
    for lo in range(0, x_all.size, _CHUNK):
        x = x_sorted[lo:lo + _CHUNK]
        j = np.rint(x / H).astype(np.int64)
        blocks, inverse = np.unique(j // _BLOCK, return_inverse=True)
        if x.size < 0.5 * _BLOCK * blocks.size:  # scattered points: the direct sum is cheaper
            result[lo:lo + x.size] = _direct_sum(x, omega, coef, derivative)
            continue
        table = _node_sums(blocks, omega, W, H)
        D = np.take(table, inverse * _BLOCK + j % _BLOCK, axis=1)                 # (P, n)
        result[lo:lo + x.size] = _horner(D, (x - j * H) / h)
    out[order] = result
    return out.reshape(np.shape(x_m))


class ISO8608Road(RoadProfile):
    """Random two-track road of an ISO 8608 class (see the module docstring).

    Parameters
    ----------
    road_class : "A".."H" (default "B")
    seed : int >= 0, seed of ``numpy.random.default_rng`` (default 0)
    tracks : "identical" | "independent" | "coherent" (default)
    n_waves : number of cosines per track (default 200)
    band_cpm : (n_min, n_max) cycles/m (default (0.01, 10.0))
    track_spacing_m : lateral distance B between the tracks for ``"coherent"`` (default 1.8 m)

    Attributes
    ----------
    frequencies_cpm : (n_waves,) wave frequencies n_k (cycles/m)
    amplitudes_m : (n_waves,) A_k (m)
    coefficients : (2, n_waves) complex c_tk with r_t(x) = Re sum_k c_tk exp(2 pi i n_k x)
    """

    x_range_m = None

    def __init__(self, road_class: str = "B", seed: int = 0, tracks: str = "coherent", n_waves: int = 200,
                 band_cpm: tuple = (0.01, 10.0), track_spacing_m: float = 1.8):
        w = Where("road")
        choice(w.at("class"), road_class, tuple(CLASS_GD_N0_M3))
        choice(w.at("tracks"), tracks, TRACK_MODES)
        integer(w.at("n_waves"), n_waves, ge=1)
        integer(w.at("seed"), seed, ge=0)
        n_min, n_max = numbers(w.at("band"), list(band_cpm), length=2, gt=0.0)
        if not n_min < n_max:
            raise w.at("band").error(list(band_cpm), "[n_min, n_max] with n_min < n_max")
        number(w.at("track_spacing"), track_spacing_m, ge=0.0)
        self.road_class, self.seed, self.tracks, self.n_waves = road_class, int(seed), tracks, int(n_waves)
        self.band_cpm, self.track_spacing_m = (n_min, n_max), float(track_spacing_m)
        self.gd_n0_m3 = CLASS_GD_N0_M3[road_class]

        rng = np.random.default_rng(self.seed)
        edges = np.geomspace(n_min, n_max, self.n_waves + 1)
        jitter = rng.random(self.n_waves)
        phases = 2.0 * np.pi * rng.random((3, self.n_waves))     # common, track 0, track 1
        self.frequencies_cpm = edges[:-1] * (edges[1:] / edges[:-1]) ** jitter
        self.amplitudes_m = np.sqrt(2.0 * band_variance(edges[:-1], edges[1:], self.gd_n0_m3))
        gamma = self.coherence(self.frequencies_cpm)
        common = np.sqrt(gamma) * np.exp(1j * phases[0])
        self.coefficients = self.amplitudes_m * (common + np.sqrt(1.0 - gamma) * np.exp(1j * phases[1:]))
        self._omega = 2.0 * np.pi * self.frequencies_cpm

    def coherence(self, n_cpm) -> np.ndarray:
        """Track coherence gamma(n) of this road's ``tracks`` mode."""
        n = np.asarray(n_cpm, dtype=float)
        if self.tracks == "identical":
            return np.ones_like(n)
        if self.tracks == "independent":
            return np.zeros_like(n)
        return isotropic_coherence(n, self.track_spacing_m)

    def psd(self, n_cpm) -> np.ndarray:
        """Target displacement PSD G_d(n) (m^3)."""
        return displacement_psd(n_cpm, self.gd_n0_m3)

    def height(self, x_m, track) -> np.ndarray:
        return per_track(lambda x, t: evaluate_cosine_sum(x, self._omega, self.coefficients[t]), x_m, track)

    def slope(self, x_m, track) -> np.ndarray:
        return per_track(lambda x, t: evaluate_cosine_sum(x, self._omega, self.coefficients[t], derivative=True),
                         x_m, track)

    def __repr__(self) -> str:
        return (f"ISO8608Road(road_class={self.road_class!r}, seed={self.seed}, tracks={self.tracks!r}, "
                f"n_waves={self.n_waves}, band_cpm={self.band_cpm}, track_spacing_m={self.track_spacing_m})")
