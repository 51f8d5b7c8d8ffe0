"""Euler-Bernoulli beam bridges: simply supported or continuous over several spans.

Modes and static influence functions come from one Hermite-cubic finite
element model of the whole deck with many elements per span:

* Modes: consistent-mass generalised eigenproblem ``K phi = omega^2 M phi``;
  shapes scaled to a maximum of 1 (so a simply supported span has
  ``Phi_j = sin(j pi x / L)`` and ``M_j = m L / 2``).  Shapes and slopes at any
  ``x`` use the element's Hermite interpolation.
* Static influence functions are exact: for Hermite elements and consistent
  nodal loads the nodal displacements and the support reactions of an
  Euler-Bernoulli beam are exact for any load position.  Bending moment and
  shear at a section then follow by statics from the reactions left of the
  section, so ``I_M`` and ``I_V`` are exact too; a deflection between nodes
  uses the Hermite interpolant (exact outside the loaded element, error
  ~ (h/L)^3 inside it).
* Modal effects ``E_j`` follow model-spec eq. 53 generalised,
  ``omega_j^2 * integral I_E(s) m Phi_j(s) ds``, by Gauss quadrature split at
  the effect point (the kink of the influence line).

The transverse position ``y`` is ignored (a beam has no width).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..validation import Table, Where, damping_ratios
from .base import Effect, ModalBridge

BEAM_KEYS = {
    "model", "spans", "EI", "mass_per_length", "width", "damping_ratio", "n_modes",
    "quasi_static_correction", "elements_per_span",
}
MAX_MODES = 200                 # modes solved at most
MAX_SPAN_M = 5000.0             # longer than any bridge span (a typo would make a crossing endless)
MAX_ELEMENTS_PER_SPAN = 2000    # dense FE matrices: (2 n_nodes)^2 entries


@dataclass(frozen=True)
class _Mesh:
    nodes_m: np.ndarray          # (n_nodes,)
    support_nodes: np.ndarray    # indices of supported nodes
    free_dofs: np.ndarray        # indices into the 2*n_nodes DOF vector (w, theta per node)


def _element_matrices(h_m: float, EI: float, m_per_len: float):
    """Hermite beam element stiffness and consistent mass (DOFs w1, t1, w2, t2)."""
    k = EI / h_m**3 * np.array([
        [12, 6 * h_m, -12, 6 * h_m],
        [6 * h_m, 4 * h_m**2, -6 * h_m, 2 * h_m**2],
        [-12, -6 * h_m, 12, -6 * h_m],
        [6 * h_m, 2 * h_m**2, -6 * h_m, 4 * h_m**2],
    ])
    m = m_per_len * h_m / 420.0 * np.array([
        [156, 22 * h_m, 54, -13 * h_m],
        [22 * h_m, 4 * h_m**2, 13 * h_m, -3 * h_m**2],
        [54, 13 * h_m, 156, -22 * h_m],
        [-13 * h_m, -3 * h_m**2, -22 * h_m, 4 * h_m**2],
    ])
    return k, m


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
    """Continuous Euler-Bernoulli beam on rigid point supports.

    Parameters
    ----------
    spans_m : sequence of float
        Span lengths (m); supports at 0 and at every span end.
    EI_Nm2 : float
        Bending stiffness (N m^2).
    mass_per_length_kg_per_m : float
    n_modes : int
    damping_ratio : float or sequence
    width_m : float
        Deck width, only for lateral positions of vehicles.
    quasi_static_correction : bool
    elements_per_span : int
    """

    lateral = False

    def __init__(self, spans_m, EI_Nm2, mass_per_length_kg_per_m, n_modes=3, damping_ratio=0.02,
                 width_m=10.0, quasi_static_correction=True, elements_per_span=60):
        c = parse_beam_config(dict(
            spans=np.atleast_1d(np.asarray(spans_m, dtype=float)).tolist(), EI=EI_Nm2,
            mass_per_length=mass_per_length_kg_per_m, n_modes=n_modes, damping_ratio=damping_ratio,
            width=width_m, quasi_static_correction=quasi_static_correction, elements_per_span=elements_per_span))
        spans = np.asarray(c.spans_m)
        self.spans_m = spans
        self.EI = c.EI_Nm2
        self.mass_per_length = c.mass_per_length_kg_per_m
        self.length_m = c.length_m
        self.width_m = c.width_m
        self.quasi_static_correction = c.quasi_static_correction
        self.supports_x_m = tuple(float(v) for v in np.concatenate([[0.0], np.cumsum(spans)]))
        self._mesh = self._build_mesh(c.elements_per_span)
        self._K, self._M = self._assemble()
        self._solve_modes(c.n_modes)
        self.damping_ratio = np.array(c.damping_ratio)
        Kff = self._K[np.ix_(self._mesh.free_dofs, self._mesh.free_dofs)]
        self._compliance = scipy.linalg.inv(Kff)
        self._compliance = 0.5 * (self._compliance + self._compliance.T)

    # ----------------------------------------------------------------- build
    def _build_mesh(self, per_span: int) -> _Mesh:
        pieces = [np.linspace(a, b, per_span + 1)[:-1] for a, b in
                  zip(self.supports_x_m[:-1], self.supports_x_m[1:])]
        nodes = np.concatenate(pieces + [[self.length_m]])
        support_nodes = np.arange(len(self.spans_m) + 1) * per_span
        fixed = 2 * support_nodes
        free = np.setdiff1d(np.arange(2 * nodes.size), fixed)
        return _Mesh(nodes, support_nodes, free)

    def _assemble(self):
        nodes = self._mesh.nodes_m
        n = 2 * nodes.size
        K = np.zeros((n, n))
        M = np.zeros((n, n))
        for e, h in enumerate(np.diff(nodes)):
            k, m = _element_matrices(h, self.EI, self.mass_per_length)
            idx = slice(2 * e, 2 * e + 4)
            K[idx, idx] += k
            M[idx, idx] += m
        return K, M

    def _solve_modes(self, n_modes: int):
        f = self._mesh.free_dofs
        w2, vec = scipy.linalg.eigh(self._K[np.ix_(f, f)], self._M[np.ix_(f, f)],
                                    subset_by_index=[0, n_modes - 1])
        full = np.zeros((2 * self._mesh.nodes_m.size, n_modes))
        full[f] = vec
        w = full[0::2]
        scale = w[np.argmax(np.abs(w), axis=0), np.arange(n_modes)]
        full /= scale
        self._modes_full = full                                  # (2 n_nodes, N)
        self.omega = np.sqrt(w2)
        self.modal_mass = np.einsum("in,ij,jn->n", full, self._M, full)

    # --------------------------------------------------------- interpolation
    def _locate(self, x_m):
        """Element index, local coordinate and element length for positions x."""
        x = np.clip(np.asarray(x_m, dtype=float), 0.0, self.length_m)
        nodes = self._mesh.nodes_m
        e = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
        h = nodes[e + 1] - nodes[e]
        return e, (x - nodes[e]) / h, h

    def _interp_rows(self, x_m, derivative=False):
        """Sparse-as-dense interpolation rows: (S, 2 n_nodes) mapping DOFs to w(x)."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float)).ravel()
        e, xi, h = self._locate(x)
        N, dN = hermite_basis(xi, h)
        rows = np.zeros((x.size, 2 * self._mesh.nodes_m.size))
        cols = 2 * e[:, None] + np.arange(4)
        np.put_along_axis(rows, cols, dN if derivative else N, axis=1)
        inside = (x >= 0.0) & (x <= self.length_m)
        rows[~inside] = 0.0
        return rows

    def mode_shapes(self, x_m, y_m=None) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        return (self._interp_rows(x) @ self._modes_full).reshape(x.shape + (self.n_modes,))

    def mode_slopes(self, x_m, y_m=None) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        return (self._interp_rows(x, derivative=True) @ self._modes_full).reshape(x.shape + (self.n_modes,))

    # ----------------------------------------------------------------- statics
    def _static_dofs(self, x_load_m):
        """Nodal displacements (2 n_nodes, S) for unit downward loads at x_load."""
        H = self._interp_rows(x_load_m)                      # consistent nodal loads
        f = self._mesh.free_dofs
        u = np.zeros((H.shape[1], H.shape[0]))
        u[f] = self._compliance @ H[:, f].T
        return u, H

    def flexibility(self, xp_m, yp_m, x_m, y_m) -> np.ndarray:
        u, _ = self._static_dofs(x_m)
        return self._interp_rows(xp_m) @ u

    def reactions(self, x_load_m) -> np.ndarray:
        """Support reactions (N, up positive), shape (n_supports, S), per unit load."""
        u, H = self._static_dofs(x_load_m)
        sup = 2 * self._mesh.support_nodes
        return H[:, sup].T - self._K[sup] @ u      # K u = f + r, r up = -r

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
        if effect.kind == "moment":
            return ((p - xs[left])[:, None] * R[left]).sum(axis=0) - load_left * (p - x)
        return R[left].sum(axis=0) - load_left                  # shear V = dM/dx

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
        return d


@dataclass(frozen=True)
class BeamConfig:
    """The checked ``[bridge]`` keys of ``model = "beam"`` (SI units)."""

    spans_m: tuple
    EI_Nm2: float
    mass_per_length_kg_per_m: float
    n_modes: int
    damping_ratio: tuple
    width_m: float
    quasi_static_correction: bool
    elements_per_span: int

    @property
    def length_m(self) -> float:
        return float(sum(self.spans_m))


def parse_beam_config(cfg: dict, w: Where | None = None) -> BeamConfig:
    """Check a ``[bridge]`` table of ``model = "beam"``; ScenarioError names the key."""
    b = Table(cfg, w or Where("bridge"), BEAM_KEYS)
    spans = b.numbers("spans", scalar_ok=True, gt=0.0, le=MAX_SPAN_M)
    per_span = b.integer("elements_per_span", 60, ge=1, le=MAX_ELEMENTS_PER_SPAN)
    n_free = 2 * (len(spans) * per_span + 1) - (len(spans) + 1)
    n_modes = b.integer("n_modes", 3, ge=1, le=min(n_free, MAX_MODES))
    return BeamConfig(
        spans_m=spans, EI_Nm2=b.number("EI", gt=0.0), mass_per_length_kg_per_m=b.number("mass_per_length", gt=0.0),
        n_modes=n_modes, damping_ratio=damping_ratios(b.where.at("damping_ratio"), b.get("damping_ratio", 0.02),
                                                      n_modes),
        width_m=b.number("width", 10.0, gt=0.0), quasi_static_correction=b.boolean("quasi_static_correction", True),
        elements_per_span=per_span)


def build_beam_bridge(cfg: dict) -> BeamBridge:
    """Build a :class:`BeamBridge` from a scenario's ``[bridge]`` table."""
    c = parse_beam_config(cfg)
    return BeamBridge(spans_m=c.spans_m, EI_Nm2=c.EI_Nm2, mass_per_length_kg_per_m=c.mass_per_length_kg_per_m,
                      n_modes=c.n_modes, damping_ratio=list(c.damping_ratio), width_m=c.width_m,
                      quasi_static_correction=c.quasi_static_correction, elements_per_span=c.elements_per_span)
