"""Euler-Bernoulli beam bridges: simply supported or continuous, on rigid or elastic bearings, with damage zones.

Modes and static influence functions come from one Hermite-cubic finite
element model of the whole deck with many elements per span:

* Modes: consistent-mass generalised eigenproblem ``K phi = omega^2 M phi``,
  only the ``n_modes`` lowest pairs, by shift-invert Lanczos on the sparse
  matrices (:func:`vbi_env.bridge.eigen.lowest_modes`); shapes scaled to a
  maximum of 1 (so a simply supported span has ``Phi_j = sin(j pi x / L)`` and
  ``M_j = m L / 2``).  Shapes and slopes at any ``x`` use the element's
  Hermite interpolation.  The eigenpairs are kept in the disk cache
  ``$VBI_CACHE_DIR/beam/<sha256 of spans, EI, mass, elements_per_span>.npz``
  (:mod:`vbi_env.cache`); damping, width and the correction flag are not part
  of the key, and more modes than cached are re-solved.  The flexibility
  matrix and the sampled residual modes of the crossings
  (:func:`vbi_env.coupling.system.residual_modes`) are kept there too, so a
  beam read from the cache needs no scipy.
* Static influence functions are exact: for Hermite elements and consistent
  nodal loads the nodal displacements and the support reactions of an
  Euler-Bernoulli beam are exact for any load position.  Bending moment and
  shear at a section then follow by statics from the reactions left of the
  section, so ``I_M`` and ``I_V`` are exact too; a deflection between nodes
  uses the Hermite interpolant (exact outside the loaded element, error
  ~ (h/L)^3 inside it).  The flexibility matrix comes from the banded
  Cholesky factor of the free-DOF stiffness (half-bandwidth 3).
* Modal effects ``E_j`` follow eq. 53 of Kirkegaard et al. (1997) generalised,
  ``omega_j^2 * integral I_E(s) m Phi_j(s) ds``, by Gauss quadrature split at
  the effect point (the kink of the influence line).

Damage, bearings and Rayleigh damping
-------------------------------------
* ``[[bridge.damage]]`` zones (:mod:`vbi_env.bridge.damage`) multiply ``EI`` of
  the elements inside them; the mesh puts nodes on every zone edge (each
  sub-segment of a span gets its share of ``elements_per_span``, at least one).
* ``support_k_v`` (N/m, one per support, ``inf`` = rigid, the default) makes a
  support an elastic bearing: a spring on its ``w`` DOF instead of ``w = 0``.
  ``support_k_r`` (N m/rad, one per support, 0 = pinned, the default;
  ``inf`` = clamped) adds a rotational spring on its slope DOF.  The reaction
  of an elastic bearing is ``k_v w``; the couple of a rotational spring
  (``-k_r w'``) enters the bending moment of every section right of it, so at
  such a support the moment is the one just right of it (just left at the
  last support).
* ``rayleigh = [alpha, beta]`` (1/s, s): damping ``C = alpha M + beta K``,
  which is diagonal in the modes, ``zeta_j = alpha / (2 omega_j) + beta omega_j / 2``
  (:mod:`vbi_env.bridge.damping`).

The Hermite element is exact for these cases as well: nodal displacements and
reactions of a beam with piecewise-constant ``EI`` (steps at nodes) and point
springs at nodes are exact for any load position.  Without any of these keys
the model is the one above, unchanged.

The transverse position ``y`` is ignored (a beam has no width).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..cache import cache_file, read_arrays, write_arrays
from .. import schema
from ..errors import ScenarioError
from ..schema import MAX_ELEMENTS, MAX_ELEMENTS_PER_SPAN, MAX_MODES, MAX_SPAN_M, by_name, read_key  # noqa: F401
from ..validation import Table, Where, is_number
from .base import Effect, ModalBridge
from .damage import DamageZone, parse_damage, stiffness_factor, zone_edges
from .damping import modal_damping, parse_damping
from .eigen import lowest_modes, scale_to_unit_peak

#: Bump when the cached content or its meaning changes.
CACHE_FORMAT = 1
CACHE_KIND = "beam"
#: Half-bandwidth of the Hermite beam matrices (an element couples 4 consecutive DOFs).
BANDWIDTH = 3

#: the keys of a merged beam ``[bridge]`` table (its ``file`` is merged in before it is read)
BEAM_KEYS = schema.names(schema.BEAM) - {"file"}
_KEY = by_name(schema.BEAM)
BREAK_MERGE = 1e-6              # zone edges closer than this fraction of a span share one node


@dataclass(frozen=True)
class BeamMesh:
    """Nodes of the beam FE model and its supported DOFs.

    ``nodes_m`` (n_nodes,) positions (m); ``support_nodes`` indices of the
    supported nodes; ``free_dofs`` indices into the ``2 n_nodes`` DOF vector
    (``w, theta`` per node) that are not held by a support.
    """

    nodes_m: np.ndarray
    support_nodes: np.ndarray
    free_dofs: np.ndarray


def _span_nodes(a_m: float, b_m: float, per_span: int, breaks_m) -> np.ndarray:
    """Nodes of one span ``[a, b)`` (m): ``per_span`` equal elements, or, with
    ``breaks_m`` inside the span, each sub-segment its share (at least one).
    Breaks closer than ``BREAK_MERGE`` times the span to each other or to a
    support are merged (no sliver elements)."""
    tol = BREAK_MERGE * (b_m - a_m)
    inner = []
    for v in sorted(breaks_m):
        if a_m + tol < v < b_m - tol and (not inner or v - inner[-1] > tol):
            inner.append(v)
    if not inner:
        return np.linspace(a_m, b_m, per_span + 1)[:-1]
    edges = np.array([a_m, *inner, b_m])
    counts = np.maximum(np.ceil(per_span * np.diff(edges) / (b_m - a_m) - 1e-9).astype(int), 1)
    return np.concatenate([np.linspace(lo, hi, n + 1)[:-1] for lo, hi, n in zip(edges[:-1], edges[1:], counts)])


def beam_mesh(supports_x_m, per_span: int, breaks_m=(), rigid=None, clamped=None) -> BeamMesh:
    """Nodes of the beam FE model and its supported DOFs.

    ``per_span`` equal elements in every span between consecutive supports (m),
    with extra nodes at ``breaks_m`` (zone edges, m).  ``rigid`` / ``clamped``
    (bool per support; default all rigid, none clamped) say which supports
    hold ``w = 0`` and which hold ``w' = 0``.
    """
    xs = np.asarray(supports_x_m, dtype=float)
    pieces = [_span_nodes(a, b, per_span, breaks_m) for a, b in zip(xs[:-1], xs[1:])]
    nodes = np.concatenate(pieces + [xs[-1:]])
    support_nodes = np.concatenate([[0], np.cumsum([p.size for p in pieces])])
    rigid = np.ones(xs.size, bool) if rigid is None else np.asarray(rigid, bool)
    clamped = np.zeros(xs.size, bool) if clamped is None else np.asarray(clamped, bool)
    fixed = np.concatenate([2 * support_nodes[rigid], 2 * support_nodes[clamped] + 1])
    free = np.setdiff1d(np.arange(2 * nodes.size), fixed)
    return BeamMesh(nodes, support_nodes, free)


def element_matrices(h_m, EI_Nm2, mass_per_length_kg_per_m: float):
    """Hermite beam element stiffness and consistent mass (DOFs w1, t1, w2, t2).

    ``h_m`` is a scalar or an array of element lengths (m), ``EI_Nm2`` a scalar
    or one bending stiffness per element (N m^2); returns ``(k, m)`` of shape
    ``h_m.shape + (4, 4)`` in N/m-based units and kg.
    """
    h = np.asarray(h_m, dtype=float)[..., None, None]
    EI_Nm2 = np.asarray(EI_Nm2, dtype=float)[..., None, None]
    a = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    b = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22], [-13, -3, -22, 4]], float)
    powers = np.array([0, 1, 0, 1])                       # h^(p_i + p_j) for rotation DOFs
    hp = h ** (powers[:, None] + powers[None, :])
    return EI_Nm2 / h**3 * a * hp, mass_per_length_kg_per_m * h / 420.0 * b * hp


def assemble_beam(nodes_m, EI_Nm2, mass_per_length_kg_per_m: float):
    """Global stiffness and consistent mass (dense, ``2 n_nodes`` square: a few
    hundred DOFs) of Hermite elements between consecutive ``nodes_m``
    (``EI_Nm2``: a scalar or one value per element)."""
    nodes = np.asarray(nodes_m, dtype=float)
    k, m = element_matrices(np.diff(nodes), EI_Nm2, mass_per_length_kg_per_m)   # (E, 4, 4)
    dofs = 2 * np.arange(nodes.size - 1)[:, None] + np.arange(4)                # (E, 4)
    rows, cols = dofs[:, :, None], dofs[:, None, :]
    n = 2 * nodes.size
    K, M = np.zeros((n, n)), np.zeros((n, n))
    np.add.at(K, (rows, cols), k)
    np.add.at(M, (rows, cols), m)
    return K, M


def upper_band(A, bandwidth: int) -> np.ndarray:
    """Upper banded storage ``ab[bandwidth + i - j, j] = A[i, j]`` (LAPACK, scipy
    ``cholesky_banded``) of a symmetric matrix with that half-bandwidth."""
    n = A.shape[0]
    ab = np.zeros((bandwidth + 1, n))
    for d in range(bandwidth + 1):
        ab[bandwidth - d, d:] = np.diagonal(A, d)
    return ab


def stiffness_factorisation(Kff: np.ndarray) -> np.ndarray:
    """Banded Cholesky factor of the free-DOF stiffness; a ScenarioError when
    it is not positive definite in floating point (a damage factor or a
    bearing stiffness so small against ``EI`` that the deck is a mechanism)."""
    import scipy.linalg         # here: 0.2-0.3 s to import, which a beam read from the disk cache never pays

    try:
        return scipy.linalg.cholesky_banded(upper_band(Kff, BANDWIDTH))
    except np.linalg.LinAlgError:
        raise ScenarioError("bridge: the beam's stiffness matrix is singular in floating point; a damage factor or "
                            "a support_k_v / support_k_r value is too small against EI (raise it)") from None


def hermite_basis(xi, h_m):
    """Hermite shape functions and their x-derivatives at local ``xi`` in [0, 1].

    Returns ``(N, dN)`` each of shape xi.shape + (4,) for DOFs (w1, t1, w2, t2).
    """
    xi = np.asarray(xi, dtype=float)
    h = np.asarray(h_m, dtype=float)
    N = np.stack([
        1 - 3 * xi**2 + 2 * xi**3,
        h * (xi - 2 * xi**2 + xi**3),
        3 * xi**2 - 2 * xi**3,
        h * (-xi**2 + xi**3),
    ], axis=-1)
    dN = np.stack([
        (-6 * xi + 6 * xi**2) / h,
        1 - 4 * xi + 3 * xi**2,
        (6 * xi - 6 * xi**2) / h,
        -2 * xi + 3 * xi**2,
    ], axis=-1)
    return N, dN


class BeamBridge(ModalBridge):
    """Continuous Euler-Bernoulli beam on point supports (rigid by default).

    Parameters
    ----------
    spans_m : sequence of float
        Span lengths (m); supports at 0 and at every span end.
    EI_Nm2 : float
        Bending stiffness (N m^2) of the undamaged beam.
    mass_per_length_kg_per_m : float
        Mass per unit length (kg/m).
    n_modes : int
        Number of modes kept (the lowest).
    damping_ratio : float or sequence, optional
        Modal damping ratio(s) (default 0.02); not with ``rayleigh``.
    width_m : float
        Deck width, only for lateral positions of vehicles.
    quasi_static_correction : bool
    elements_per_span : int
        Hermite elements per span (equal lengths; more where damage zones
        split a span).
    use_cache : bool
        Read / write the eigenpairs in the disk cache (module docstring).
    damage : sequence of DamageZone or of dict(x0, x1, factor)
        Zones whose ``EI`` is multiplied by ``factor`` (module docstring).
    support_k_v : sequence of float, optional
        Vertical stiffness of each support (N/m, in order along x; ``inf`` =
        rigid).  Default: all rigid.
    support_k_r : sequence of float, optional
        Rotational stiffness of each support (N m/rad; 0 = pinned, ``inf`` =
        clamped).  Default: all pinned.
    rayleigh : (float, float), optional
        ``(alpha (1/s), beta (s))`` of Rayleigh damping, instead of ``damping_ratio``.
    """

    lateral = False

    def __init__(self, spans_m, EI_Nm2, mass_per_length_kg_per_m, n_modes=3, damping_ratio=None,
                 width_m=10.0, quasi_static_correction=True, elements_per_span=60, use_cache=True,
                 damage=(), support_k_v=None, support_k_r=None, rayleigh=None):
        optional = {"damping_ratio": damping_ratio, "support_k_v": support_k_v, "support_k_r": support_k_r,
                    "rayleigh": rayleigh}
        cfg = {"spans": np.atleast_1d(np.asarray(spans_m, dtype=float)).tolist(), "EI": EI_Nm2,
               "mass_per_length": mass_per_length_kg_per_m, "n_modes": n_modes, "width": width_m,
               "quasi_static_correction": quasi_static_correction, "elements_per_span": elements_per_span,
               "damage": [z.as_table() if isinstance(z, DamageZone) else dict(z) for z in damage],
               **{k: (list(v) if isinstance(v, (tuple, np.ndarray)) else v)
                  for k, v in optional.items() if v is not None}}
        self._build(parse_beam_config(cfg), use_cache)

    @classmethod
    def from_config(cls, config: "BeamConfig", use_cache: bool = True) -> "BeamBridge":
        """The beam of a checked :class:`BeamConfig` (``Scenario.bridge_config``), not checked again."""
        bridge = cls.__new__(cls)
        bridge._build(config, use_cache)
        return bridge

    def _build(self, c: "BeamConfig", use_cache: bool) -> None:
        spans = np.asarray(c.spans_m)
        self.spans_m = spans
        self.EI = c.EI_Nm2
        self.mass_per_length = c.mass_per_length_kg_per_m
        self.length_m = c.length_m
        self.width_m = c.width_m
        self.quasi_static_correction = c.quasi_static_correction
        self.supports_x_m = tuple(float(v) for v in np.concatenate([[0.0], np.cumsum(spans)]))
        self.elements_per_span = c.elements_per_span
        self.damage = c.damage
        self.support_k_v = np.asarray(c.support_k_v)
        self.support_k_r = np.asarray(c.support_k_r)
        self.rayleigh = c.rayleigh
        self._mesh = c.mesh
        self._K, self._M = assemble_beam(self._mesh.nodes_m, self.element_EI_Nm2, self.mass_per_length)
        self._add_support_springs()
        f = self._mesh.free_dofs
        self._Kff = self._K[np.ix_(f, f)]
        self._use_cache = use_cache
        cached = read_arrays(self._compliance_path()) if use_cache else None
        if cached is not None and "compliance" in cached:
            self.__dict__["_compliance"] = cached["compliance"]     # factorised (so not singular) when it was written
        else:
            self._Kff_cholesky = stiffness_factorisation(self._Kff)
        self.omega, self._modes_full = self._modes(c.n_modes, use_cache)      # (N,), (2 n_nodes, N)
        self.modal_mass = np.einsum("in,in->n", self._modes_full, self._M @ self._modes_full)
        self.damping_ratio = modal_damping(c.damping_ratio, c.rayleigh, self.omega)

    @property
    def element_EI_Nm2(self) -> np.ndarray:
        """Bending stiffness of each element (N m^2): ``EI`` times the damage factor at its midpoint."""
        nodes = self._mesh.nodes_m
        return self.EI * stiffness_factor(self.damage, 0.5 * (nodes[:-1] + nodes[1:]))

    def _add_support_springs(self) -> None:
        """Finite vertical and non-zero rotational support springs on the
        supports' ``w`` and ``w'`` DOFs of ``self._K``."""
        w_dofs = 2 * self._mesh.support_nodes
        for dofs, k in ((w_dofs, self.support_k_v), (w_dofs + 1, self.support_k_r)):
            finite = np.isfinite(k)
            self._K[dofs[finite], dofs[finite]] += k[finite]

    # ----------------------------------------------------------------- modes
    def cache_payload(self) -> dict:
        """Everything that determines the modes (the disk cache key, :mod:`vbi_env.cache`)."""
        payload = {"format": CACHE_FORMAT, "spans_m": [float(v) for v in self.spans_m], "EI_Nm2": self.EI,
                   "mass_per_length_kg_per_m": self.mass_per_length, "elements_per_span": self.elements_per_span}
        if self.damage:
            payload["damage"] = [[z.x0, z.x1, z.factor] for z in self.damage]
        if not np.all(np.isinf(self.support_k_v)) or np.any(self.support_k_r != 0.0):
            payload["supports"] = [[repr(float(v)), repr(float(r))] for v, r in zip(self.support_k_v, self.support_k_r)]
        return payload

    def residual_cache_payload(self) -> dict | None:
        """The disk-cache key of the beam's sampled residual modes
        (:func:`vbi_env.coupling.system.residual_modes`): the stiffness and the
        modes they subtract, bit for bit; None without the disk cache."""
        if not getattr(self, "_use_cache", False):
            return None
        import hashlib

        digest = hashlib.sha256()
        for arr in (self.omega, self._modes_full, self.modal_mass):
            a = np.ascontiguousarray(arr, dtype=float)
            digest.update(str(a.shape).encode() + a.tobytes())
        return {**self.cache_payload(), "content": "residual_modes", "modes_sha256": digest.hexdigest(),
                "quasi_static_correction": bool(self.quasi_static_correction)}

    def _modes(self, n_modes: int, use_cache: bool):
        """``(omega, full-DOF shapes)`` of the lowest ``n_modes``, from the disk
        cache when it holds at least that many for this geometry."""
        path = cache_file(CACHE_KIND, self.cache_payload())
        cached = read_arrays(path) if use_cache else None
        if cached is not None and {"omega", "modes"} <= set(cached) and cached["omega"].size >= n_modes:
            return cached["omega"][:n_modes], cached["modes"][:, :n_modes]
        omega, modes = self.solve_modes(n_modes)
        if use_cache:
            write_arrays(path, {"omega": omega, "modes": modes})
        return omega, modes

    def solve_modes(self, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
        """Lowest ``n_modes`` eigenpairs of the FE model (no cache): ``omega``
        (rad/s) and full-DOF shapes (2 n_nodes, N) scaled to ``max |w| = 1``."""
        f = self._mesh.free_dofs
        omega, vecs = lowest_modes(self._Kff, self._M[np.ix_(f, f)], n_modes)
        full = np.zeros((2 * self._mesh.nodes_m.size, n_modes))
        full[f] = vecs
        return omega, scale_to_unit_peak(full, slice(0, None, 2))

    # --------------------------------------------------------- interpolation
    def _locate(self, x_m):
        """Element index, local coordinate and element length for positions x."""
        x = np.clip(np.asarray(x_m, dtype=float), 0.0, self.length_m)
        nodes = self._mesh.nodes_m
        e = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
        h = nodes[e + 1] - nodes[e]
        return e, (x - nodes[e]) / h, h

    def _interp_weights(self, x_m, derivative: bool = False):
        """The four Hermite DOFs of each point's element and their weights.

        Returns ``(dofs, weights)``, each (S, 4): ``w(x_s) = sum_k weights[s, k]
        u[dofs[s, k]]`` (or ``w'(x_s)``); points off the deck get weight 0.
        """
        x = np.atleast_1d(np.asarray(x_m, dtype=float)).ravel()
        e, xi, h = self._locate(x)
        N, dN = hermite_basis(xi, h)
        inside = (x >= 0.0) & (x <= self.length_m)
        return 2 * e[:, None] + np.arange(4), (dN if derivative else N) * inside[:, None]

    def _interpolate(self, x_m, dof_values: np.ndarray, derivative: bool = False) -> np.ndarray:
        """``w(x)`` (S, k) of full-DOF fields ``dof_values`` (2 n_nodes, k)."""
        dofs, weights = self._interp_weights(x_m, derivative)
        return np.einsum("sd,sdk->sk", weights, dof_values[dofs])

    def mode_shapes(self, x_m, y_m=None) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        return self._interpolate(x, self._modes_full).reshape(x.shape + (self.n_modes,))

    def mode_slopes(self, x_m, y_m=None) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        return self._interpolate(x, self._modes_full, derivative=True).reshape(x.shape + (self.n_modes,))

    # ----------------------------------------------------------------- statics
    def _compliance_path(self):
        """The disk-cache file of :attr:`_compliance` (it depends on the stiffness only)."""
        return cache_file(CACHE_KIND, {**self.cache_payload(), "content": "compliance"})

    @functools.cached_property
    def _compliance(self) -> np.ndarray:
        """Full-DOF flexibility matrix (2 n_nodes square, m/N): ``K_ff^-1`` from
        the banded Cholesky factor on the free DOFs, zero on the supported ones.
        A few hundred DOFs: formed once (about 1 ms), it turns every static
        solve into a gather of four columns per load point.  Kept in the disk
        cache beside the modes (read back bit for bit), so a beam read from
        the cache never imports scipy (0.2-0.3 s)."""
        import scipy.linalg

        f = self._mesh.free_dofs
        n = 2 * self._mesh.nodes_m.size
        C = np.zeros((n, n))
        C[np.ix_(f, f)] = scipy.linalg.cho_solve_banded((self._Kff_cholesky, False), np.eye(f.size))
        if getattr(self, "_use_cache", False):
            write_arrays(self._compliance_path(), {"compliance": C})
        return C

    def _unit_load_displacements(self, x_m) -> np.ndarray:
        """DOF displacements (2 n_nodes, S) under unit downward forces at ``x_m``
        (consistent nodal loads ``N(x)``: four compliance columns per point)."""
        dofs, weights = self._interp_weights(x_m)
        return np.einsum("sd,sdn->ns", weights, self._compliance[dofs])     # C symmetric: gather rows

    def flexibility(self, xp_m, yp_m, x_m, y_m) -> np.ndarray:
        return self._interpolate(xp_m, self._unit_load_displacements(x_m))

    def _support_fields(self, dofs: np.ndarray, k: np.ndarray) -> np.ndarray:
        """DOF fields ``z`` (2 n_nodes, n_supports): ``z_k . h`` is the force
        (up) or couple (against ``w'``) that support ``k`` exerts on its DOF
        ``dofs[k]``, for any consistent load vector ``h``.

        A held DOF (``k = inf``): ``K u = h + r`` with ``u_d = 0`` gives the
        force on the beam ``r_d = K_df K_ff^-1 h_f - h_d``, so
        ``z = e_d - K_ff^-1 K_fd`` (``-r_d = z . h``).  A spring: ``-r_d = k u_d``
        with ``u = K^-1 h``, so ``z = k K^-1 e_d``.  ``k = 0``: ``z = 0``.
        """
        C = self._compliance
        z = np.zeros((C.shape[0], dofs.size))
        for j, (d, kj) in enumerate(zip(dofs, k)):
            if np.isinf(kj):
                z[:, j] = -C @ self._K[:, d]
                z[d, j] = 1.0
            elif kj != 0.0:
                z[:, j] = kj * C[:, d]
        return z

    @functools.cached_property
    def _reaction_fields(self) -> np.ndarray:
        """DOF fields ``z`` (2 n_nodes, n_supports) with vertical reaction
        ``R_k = z_k . h`` (N, up positive) for any consistent load vector ``h``
        (:meth:`_support_fields` on the supports' ``w`` DOFs)."""
        return self._support_fields(2 * self._mesh.support_nodes, self.support_k_v)

    @functools.cached_property
    def _couple_fields(self) -> np.ndarray | None:
        """DOF fields of the supports' couples on the beam, ``Q_k = z_k . h``
        (N m, positive in the sense of ``w'``: ``Q = -k_r w'`` for a spring); None
        when every support is pinned."""
        if np.all(self.support_k_r == 0.0):
            return None
        return -self._support_fields(2 * self._mesh.support_nodes + 1, self.support_k_r)

    def reactions(self, x_load_m) -> np.ndarray:
        """Support reactions (N, up positive), shape (n_supports, S), per unit load."""
        return self._interpolate(x_load_m, self._reaction_fields).T

    def influence(self, effect: Effect, x_m, y_m=None) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x_m, dtype=float)).ravel()
        p = float(effect.x_m)
        if effect.kind == "deflection":
            return self.flexibility(np.array([p]), None, x, None)[0]
        R = self.reactions(x)
        xs = np.asarray(self.supports_x_m)
        if effect.kind == "reaction":
            return R[int(np.argmin(np.abs(xs - p)))]
        left = xs <= p + 1e-9
        load_left = (x < p).astype(float)
        if effect.kind == "shear":
            return R[left].sum(axis=0) - load_left              # V = dM/dx
        moment = ((p - xs[left])[:, None] * R[left]).sum(axis=0) - load_left * (p - x)
        if self._couple_fields is not None:
            # a couple Q at x_k raises the sagging moment right of x_k by Q
            # (virtual work of EI w'' against Q w'); at the last support: just left of it
            left_couples = left & (xs < self.length_m - 1e-9 * self.length_m)
            moment = moment + self._interpolate(x, self._couple_fields).T[left_couples].sum(axis=0)
        return moment

    def modal_effect(self, effect: Effect) -> np.ndarray:
        if effect.kind == "deflection":
            return self.mode_shapes(np.array([effect.x_m]))[0]
        breaks = np.union1d(self._mesh.nodes_m, [np.clip(effect.x_m, 0, self.length_m)])
        gx, gw = np.polynomial.legendre.leggauss(4)
        a, b = breaks[:-1, None], breaks[1:, None]
        xq = (0.5 * (b - a) * gx + 0.5 * (a + b)).ravel()
        wq = (0.5 * (b - a) * gw).ravel()
        infl = self.influence(effect, xq)
        phi = self.mode_shapes(xq)
        return self.omega**2 * self.mass_per_length * ((wq * infl) @ phi)

    def describe(self) -> dict:
        d = super().describe()
        d.update(model="beam", spans_m=[float(s) for s in self.spans_m], EI_Nm2=self.EI,
                 mass_per_length_kg_per_m=self.mass_per_length)
        if self.damage:
            d["damage"] = [{"x0_m": z.x0, "x1_m": z.x1, "factor": z.factor} for z in self.damage]
        if not np.all(np.isinf(self.support_k_v)):
            d["support_k_v_N_per_m"] = [float(v) for v in self.support_k_v]
        if np.any(self.support_k_r != 0.0):
            d["support_k_r_Nm_per_rad"] = [float(v) for v in self.support_k_r]
        if self.rayleigh is not None:
            d["rayleigh_alpha_beta"] = list(self.rayleigh)
        return d


@dataclass(frozen=True)
class BeamConfig:
    """The checked ``[bridge]`` keys of ``model = "beam"`` (SI units).

    ``support_k_v`` (N/m, ``inf`` = rigid) and ``support_k_r`` (N m/rad, 0 =
    pinned, ``inf`` = clamped) have one value per support; ``rayleigh`` is
    ``(alpha, beta)`` or None (then ``damping_ratio`` holds); ``mesh`` is the
    FE mesh these keys define.
    """

    spans_m: tuple
    EI_Nm2: float
    mass_per_length_kg_per_m: float
    n_modes: int
    damping_ratio: tuple
    width_m: float
    quasi_static_correction: bool
    elements_per_span: int
    damage: tuple = ()
    support_k_v: tuple = ()
    support_k_r: tuple = ()
    rayleigh: tuple | None = None
    mesh: BeamMesh | None = field(default=None, compare=False, repr=False)   # derived from the keys above

    model: ClassVar[str] = "beam"

    @property
    def length_m(self) -> float:
        return float(sum(self.spans_m))

    @property
    def deck_m(self) -> tuple[float, float]:
        """``(length_m, width_m)`` of the deck."""
        return self.length_m, self.width_m


def _support_stiffness(b: Table, key: str, n_supports: int, default: float, zero_ok: bool) -> tuple:
    """One stiffness per support (``inf`` allowed), > 0 or, with ``zero_ok``, >= 0."""
    if key not in b:
        return (default,) * n_supports
    value = b.get(key)

    def ok(v) -> bool:
        return is_number(v) and not math.isnan(v) and (v >= 0.0 if zero_ok else v > 0.0)

    if not isinstance(value, list) or len(value) != n_supports or not all(ok(v) for v in value):
        raise b.where.at(key).error(value, f"a list of {n_supports} numbers {'>= 0' if zero_ok else '> 0'} "
                                           f"(one per support, in order along x; inf = rigid)")
    return tuple(float(v) for v in value)


def parse_beam_config(cfg: dict, w: Where | None = None) -> BeamConfig:
    """Check a ``[bridge]`` table of ``model = "beam"`` (keys: :data:`vbi_env.schema.BEAM`);
    ScenarioError names the key."""
    b = Table(cfg, w or Where("bridge"), BEAM_KEYS)
    spans = read_key(b, _KEY["spans"])
    per_span = read_key(b, _KEY["elements_per_span"])
    length = float(sum(spans))
    damage = parse_damage(b, length)
    k_v = _support_stiffness(b, "support_k_v", len(spans) + 1, math.inf, zero_ok=False)
    k_r = _support_stiffness(b, "support_k_r", len(spans) + 1, 0.0, zero_ok=True)
    supports = np.concatenate([[0.0], np.cumsum(spans)])
    mesh = beam_mesh(supports, per_span, zone_edges(damage), rigid=np.isinf(k_v), clamped=np.isinf(k_r))
    n_elements = mesh.nodes_m.size - 1
    if n_elements > MAX_ELEMENTS:
        key = "elements_per_span" if "elements_per_span" in b else "spans"
        raise b.where.at(key).error(b.get(key), f"at most {MAX_ELEMENTS} elements in all ({len(spans)} spans x "
                                                f"{per_span} elements per span = {n_elements})")
    n_modes = read_key(b, _KEY["n_modes"], ge=1, le=min(mesh.free_dofs.size, MAX_MODES))
    damping_ratio, rayleigh = parse_damping(b, n_modes)
    return BeamConfig(
        spans_m=spans, EI_Nm2=read_key(b, _KEY["EI"]), mass_per_length_kg_per_m=read_key(b, _KEY["mass_per_length"]),
        n_modes=n_modes, damping_ratio=damping_ratio,
        width_m=read_key(b, _KEY["width"]), quasi_static_correction=read_key(b, _KEY["quasi_static_correction"]),
        elements_per_span=per_span, damage=damage, support_k_v=k_v, support_k_r=k_r, rayleigh=rayleigh, mesh=mesh)


def build_beam_bridge(cfg: "BeamConfig | dict") -> BeamBridge:
    """Build a :class:`BeamBridge` from its checked config (a ``[bridge]`` table is checked first)."""
    return BeamBridge.from_config(cfg if isinstance(cfg, BeamConfig) else parse_beam_config(cfg))
