"""Reissner-Mindlin (thick) plate: MITC4 elements on the rectangular deck grid.

Used by :mod:`vbi_env.bridge.plate` when ``bridge.plate_theory = "mindlin"``;
the supports, columns, effects, modal data and disk cache are the plate
module's, only the matrices and the point functionals below differ.

Fields and conventions
----------------------
Three fields, each bilinear (Q1) on every rectangle of the tensor grid: the
deflection ``w`` (m, down positive) and the rotations ``beta = (beta_x,
beta_y)`` (rad) with ``beta = grad w`` in the thin (Kirchhoff) limit, so the
nodal DOFs ``(w, beta_x, beta_y)`` take the places of the Kirchhoff element's
``(u, u_x, u_y)``: a simply supported line ``x = const`` is ``w = beta_y = 0``
(the "hard" simple support of the closed-form Navier solutions) and a column's
rotational springs act on ``beta_x, beta_y`` (the rotation of the deck's
normal, to which a monolithic column top is tied).

Energy (per unit area), with ``D = E t^3 / (12 (1 - nu^2))``, the shear
rigidity ``S = k G t``, ``G = E / (2 (1 + nu))`` and the shear correction factor
``k = 5/6``::

    bending  D [(1 - nu) kappa : kappa + nu (tr kappa)^2] / 2,  kappa = sym grad beta
    shear    S |gamma|^2 / 2,                                  gamma = grad w - beta
    kinetic  rho t w'^2 / 2 + rho t^3 / 12 |beta'|^2 / 2         (rotary inertia)

Effects: ``m_x = -D (d beta_x/dx + nu d beta_y/dy)`` (sagging positive, as in
the Kirchhoff module, where ``beta = grad w``), ``q_x = S gamma_x`` (equal to
``dm_x/dx + dm_xy/dy`` by the rotational equilibrium of the plate).

Element: MITC4 (Bathe & Dvorkin 1985)
-------------------------------------
Equal-order bilinear shear strains lock as ``t -> 0`` (the element cannot
make ``gamma = 0`` without ``w`` and ``beta`` vanishing).  MITC4 replaces
``gamma_x`` by its interpolant from the midpoints of the element's two edges
along x (constant in x, linear in y) and ``gamma_y`` likewise, the tying of the
FEniCS-Shells MITC4 demo.  On a rectangle this tied strain equals the true
``gamma_x`` on the element's mid-line in x, because ``w_x - beta_x`` is linear
in y there, so its energy is integrated exactly by a 1 x 2 Gauss rule (1 point
in x, 2 in y) applied to the untied strain; likewise ``gamma_y`` with 2 x 1.
That is how it is assembled here, with scikit-fem bases on those custom
rules; bending and mass use the full 2 x 2 rule.  The element passes the
patch test, has no spurious zero-energy modes and converges to the Kirchhoff
plate as ``t -> 0`` (tests/test_plate_mindlin.py).  It is second order
(frequencies ``~ h^2``), so it needs a finer mesh than the bicubic Kirchhoff
element: about 4x the elements per direction for the same accuracy.

Under a concentrated load a Mindlin plate's deflection is logarithmically
singular (the shear part), so the wheel-point flexibility grows slowly with
mesh refinement (by ``P ln 2 / (2 pi S)`` per halving of ``h``, 1.6e-11 m/N
for the Asvej deck, under 0.1 % of its static deflection); deflections away
from the load converge normally.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

#: Shear correction factor of a homogeneous rectangular section (Reissner's).
SHEAR_CORRECTION = 5.0 / 6.0
#: Field index of the nodal DOFs: deflection, rotation about-x-gradient, about-y-gradient.
W, BETA_X, BETA_Y = 0, 1, 2
_GAUSS_2 = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)     # 2-point Gauss on [0, 1]


class MindlinMatrices(NamedTuple):
    """Assembled plate matrices before supports.

    ``K`` (N/m, N/rad, N m/rad blocks) and consistent ``M`` (kg, kg m^2) in CSR;
    ``nodal_dofs[f, n]``: global DOF of field ``f`` (``W``, ``BETA_X``,
    ``BETA_Y``) at mesh node ``n``.
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    nodal_dofs: np.ndarray


def shear_rigidity(geom) -> float:
    """``S = k G t`` (N/m) of a :class:`~vbi_env.bridge.plate.PlateGeometry`,
    ``k = 5/6``, ``G = E / (2 (1 + nu))``."""
    return SHEAR_CORRECTION * geom.E / (2.0 * (1.0 + geom.nu)) * geom.thickness


def _reference_axis_of_x(basis) -> int:
    """Which reference coordinate (0 or 1) runs along physical x in every element."""
    DF = basis.mapping.DF(np.array([[0.5], [0.5]]))          # DF[i, j] = dx_i / dxi_j
    along = np.abs(DF[0, :, :, 0])                            # (2, n_elements)
    axis = int(np.argmax(along[:, 0]))
    if not np.all(along[1 - axis] <= 1e-12 * along[axis]):
        raise AssertionError("MITC4 assembly needs axis-parallel rectangles")
    return axis


def _directional_rule(axis_of_x: int, one_point_along_x: bool):
    """Reference quadrature (points (2, 2), weights (2,)) with one point along
    one physical direction and two Gauss points along the other."""
    single, pair = np.full(2, 0.5), _GAUSS_2
    along_x, along_y = (single, pair) if one_point_along_x else (pair, single)
    points = np.empty((2, 2))
    points[axis_of_x], points[1 - axis_of_x] = along_x, along_y
    return points, np.full(2, 0.5)


def assemble_mindlin(mesh, geom) -> MindlinMatrices:
    """MITC4 stiffness and consistent mass (with rotary inertia) on a ``MeshQuad``
    tensor mesh (module docstring).

    Parameters
    ----------
    mesh : skfem.MeshQuad of axis-parallel rectangles
    geom : :class:`~vbi_env.bridge.plate.PlateGeometry` (``E``, ``nu``,
        ``thickness``, ``density``; supports are added by the caller)
    """
    from skfem import Basis, BilinearForm, ElementQuad1, ElementVector
    from skfem.helpers import ddot

    element = ElementVector(ElementQuad1(), 3)
    full = Basis(mesh, element, intorder=2)
    axis = _reference_axis_of_x(full)
    D, nu, shear_npm = geom.flexural_rigidity, geom.nu, shear_rigidity(geom)
    mass_per_area = geom.mass_per_area
    rotary = mass_per_area * geom.thickness**2 / 12.0      # rho t^3 / 12 (kg)

    def curvature(u):                       # sym grad beta, (2, 2, ...)
        g = u.grad[1:]
        return 0.5 * (g + np.swapaxes(g, 0, 1))

    @BilinearForm
    def bending(u, v, _):
        ku, kv = curvature(u), curvature(v)
        return D * ((1.0 - nu) * ddot(ku, kv) + nu * (ku[0, 0] + ku[1, 1]) * (kv[0, 0] + kv[1, 1]))

    def shear(direction: int):
        @BilinearForm
        def form(u, v, _):
            gu = u.grad[0, direction] - u[1 + direction]
            gv = v.grad[0, direction] - v[1 + direction]
            return shear_npm * gu * gv
        return form

    @BilinearForm
    def mass(u, v, _):
        return (mass_per_area * u[0] * v[0]
                + rotary * (u[1] * v[1] + u[2] * v[2]))

    K = bending.assemble(full)
    for direction in (0, 1):
        rule = _directional_rule(axis, one_point_along_x=(direction == 0))
        K = K + shear(direction).assemble(Basis(mesh, element, quadrature=rule))
    return MindlinMatrices(K.tocsr(), mass.assemble(full).tocsr(), full.nodal_dofs)


# ============================================================ evaluation
def _linear_1d(t: np.ndarray, h: np.ndarray, order: int) -> np.ndarray:
    """Linear Lagrange basis (2, P) on an element of length ``h`` at local
    ``t in [0, 1]``: value (order 0) or d/dx (order 1); zero beyond."""
    if order == 0:
        return np.array([1.0 - t, t])
    if order == 1:
        return np.array([-1.0 / h, 1.0 / h])
    return np.zeros((2, t.size))


def field_matrix(fe, x, y, field: int = W, dx: int = 0, dy: int = 0,
                 side: str = "right", x_at_element_middle: bool = False) -> sp.csr_matrix:
    """Sparse (P, n_dofs) matrix giving ``d^(dx+dy) field / dx^dx dy^dy`` at points.

    ``fe`` is a :class:`vbi_env.bridge.plate.PlateFE` whose ``node_dofs`` hold
    the ``(w, beta_x, beta_y)`` DOFs.  ``side`` puts points on a grid line into
    the element after (``"right"``) or before (``"left"``) it.
    ``x_at_element_middle`` evaluates at the mid-line in x of the element
    containing each point (the MITC4 tying line of ``gamma_x``).  Points off
    the deck give zero rows.
    """
    from .plate_fe import locate_on_deck       # deferred: plate_fe imports this module

    x, y = np.ravel(x).astype(float), np.ravel(y).astype(float)
    inside, (ix, tx, hx), (iy, ty, hy) = locate_on_deck(fe, x, y, side)
    if x_at_element_middle:
        tx = np.full_like(tx, 0.5)
    bx, by = _linear_1d(tx, hx, dx), _linear_1d(ty, hy, dy)
    rows, cols, vals = [], [], []
    for a in (0, 1):
        for b in (0, 1):
            vals.append(bx[a] * by[b] * inside)
            cols.append(fe.node_dofs[ix + a, iy + b, field])
            rows.append(np.arange(x.size))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(x.size, fe.n_dofs))


def deflection_matrix(fe, x, y, dx: int = 0, dy: int = 0) -> sp.csr_matrix:
    """``d^(dx+dy) w / dx^dx dy^dy`` at points (``w`` and its first derivatives;
    ``dw/dx`` is constant in x within an element, so it jumps at grid lines)."""
    return field_matrix(fe, x, y, W, dx, dy)


def effect_functional(fe, geom, kind: str, x: float, y: float) -> np.ndarray:
    """Dense (n_dofs,) ``a`` with effect ``= a . u`` at one point.

    ``kind``: ``"deflection"`` (w), ``"moment"`` (``m_x``, N m/m) or
    ``"shear"`` (``q_x = S gamma_x`` with the MITC4 tied strain, N/m).
    Averaged over the elements on both sides of a grid line, as in the
    Kirchhoff module.
    """
    D, nu, shear_npm = geom.flexural_rigidity, geom.nu, shear_rigidity(geom)
    terms = {"deflection": [(1.0, W, 0, 0, False)],
             "moment": [(-D, BETA_X, 1, 0, False), (-D * nu, BETA_Y, 0, 1, False)],
             "shear": [(shear_npm, W, 1, 0, False), (-shear_npm, BETA_X, 0, 0, True)]}[kind]
    total = np.zeros(fe.n_dofs)
    for side in ("left", "right"):
        for c, field, dx, dy, middle in terms:
            row = field_matrix(fe, [x], [y], field, dx, dy, side, middle).toarray()[0]
            total += 0.5 * c * row
    return total
