"""Plate bridge: Kirchhoff plate finite elements (model-spec section 4, source 2).

The deck is a rectangular Kirchhoff (thin) plate ``0 <= x <= length``,
``0 <= y <= width`` of thickness ``t``, Young's modulus ``E``, Poisson's ratio
``nu`` and density ``rho``, on

* line supports ``w = 0`` along ``x = 0`` and ``x = length`` (``edges = "ends"``,
  the Asvej deck: pinned with rollers) or along all four edges
  (``edges = "all"``, simply supported plate, for verification);
* rigid point supports ``w = 0`` (``point_supports``);
* elastic columns, fixed at the base and monolithic with the deck
  (``columns``), see :class:`Column`.

Element choice
--------------
Bogner-Fox-Schmit (``skfem.ElementQuadBFS``): the conforming C1 bicubic
Hermite rectangle with nodal DOFs ``u, u_x, u_y, u_xy``.  The deck is a
rectangle and every support is a grid line or a grid node, so a tensor
product mesh of rectangles fits the geometry exactly, and on rectangles BFS is

* conforming (C1): deflection *and* slope are continuous, so ``mode_slopes``
  (used by the solver for the tyre dashpot ``v du/dx``) has no jumps, unlike
  the non-conforming Morley element;
* very accurate per DOF: frequencies converge as ``h^4`` (a 20 x 10 mesh of a
  simply supported plate is within 1e-4 of the analytic values);
* natural for the supports: a column's deck node carries exactly the DOFs
  its springs act on (``u`` for the axial spring, ``u_x`` / ``u_y`` for the
  rotational springs), and a simply supported line ``x = const`` is
  ``u = u_y = 0`` at its nodes.

Argyris triangles would work as well but need 3x the DOFs for the same
accuracy and do not put nodes on arbitrary column positions.  Kirchhoff rather
than Mindlin: ``t / span`` is about 1/20 to 1/40 for Asvej; shear deformation
lowers the first modes by well under 1 % (about ``(k t)^2 / 2`` with ``k`` the
wavenumber, < 2 % at the 10th mode), less than the uncertainty of the
calibrated geometry, and Kirchhoff plates have no shear locking to manage.

The mesh ``[nx, ny]`` counts elements along x and y.  Grid lines are placed
through every column and point support (``x`` and ``y`` of each), and the
elements are spread over the segments between those lines in proportion to
their lengths (at least one each), uniformly within a segment.

Columns
-------
A column of height ``h``, section ``bx x by`` (side along x, side along y)
and modulus ``Ec`` adds at its deck node

* an axial spring ``k_a = Ec bx by / h`` on ``w`` (fixed base);
* rotational springs ``4 Ec I / h`` on the slopes: ``k_rx = 4 Ec (by bx^3/12) / h``
  on ``w_x`` (column bending in the x-z plane) and
  ``k_ry = 4 Ec (bx by^3/12) / h`` on ``w_y``.  ``4EI/h`` is the stiffness of a
  fixed-base column whose top rotates without translating: the deck is stiff
  in its plane and the end bearings plus the other columns hold it
  horizontally.  (A free-swaying top would give ``EI/h``; the difference moves
  the Asvej frequencies by < 1 %, inside the calibration.)
* one third of the column mass on ``w``: the generalised mass of a fixed-free
  bar in its static (linear) axial shape.  The column's density is the deck's
  unless a column gives ``density``.

Sign conventions (base.py): ``w`` and loads down positive; plate moment
``m_x = -D (w_xx + nu w_yy)`` (N m/m, sagging positive); plate shear
``q_x = dm_x/dx + dm_xy/dy = -D (w_xxx + w_xyy)`` (N/m, positive when the part
of the deck at smaller x is pushed up, i.e. ``V = dM/dx``); reactions up
positive.  Second and third derivatives are discontinuous across element
edges: at a point on a grid line the two neighbouring elements are averaged.
``q_x`` comes from third derivatives of a bicubic and is the least accurate
effect (first order in ``h`` away from element midpoints; check it with
``mesh`` refinement).  A ``reaction`` effect is the up-positive reaction of
the support nearest to the effect point: an end line (summed over the line,
distance ``|x - x_line|``), a point support or a column (its axial spring
force), distance measured in the deck plane; on a tie the first listed wins
(end lines, then point supports, then columns, in input order).  Plate
moments are log-singular at point supports and under point loads: an effect
placed on a column or on a wheel path is mesh dependent.

Mode shapes are normalised to ``max |Phi_j| = 1`` over the nodes (largest
value positive) and ``modal_mass = Phi_j^T M Phi_j`` (kg) with the consistent
mass matrix.  Points outside the deck give zero shapes, slopes and influence
values (a load there is not on the bridge).

Disk cache
----------
Assembled matrices and eigenpairs are stored in
``$VBI_CACHE_DIR/plate/<sha256 of geometry, material and mesh>.npz``
(default ``~/.cache/vbi_env``); a second construction of the same deck loads
them instead of re-assembling.  Damping, ``n_modes`` and the correction flag
are not part of the key (more modes than cached are re-solved from the cached
matrices).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import tempfile
import warnings
import zipfile
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from ..errors import ScenarioError
from ..tomlio import read_toml
from ..validation import (Origins, Table, Where, check_keys, damping_ratios, inside, mapping,
                          string)
from .base import Effect, modal_options, ModalBridge

#: Bump when the cached content or its meaning changes.
CACHE_FORMAT = 1
DEFAULT_DAMPING_RATIO = 0.02
DEFAULT_N_MODES = 3
SOLVE_BLOCK = 16
EDGE_KINDS = ("ends", "all")
#: skfem ElementQuadBFS nodal DOF order: (d/dx order, d/dy order) per DOF.
BFS_DOF_ORDERS = ((0, 0), (1, 0), (0, 1), (1, 1))
DATA_DIR = pathlib.Path(__file__).resolve().parent.parent / "data"

PLATE_KEYS = {
    "model", "file", "length", "width", "thickness", "E", "nu", "density",
    "mesh", "edges", "damping_ratio", "n_modes", "quasi_static_correction",
    "columns", "point_supports",
}
COLUMN_KEYS = {"x", "y", "height", "section", "E", "density"}
POINT_SUPPORT_KEYS = {"x", "y"}


# ===================================================================== data
@dataclass(frozen=True)
class Column:
    """Elastic column under the deck at ``(x, y)`` (m), fixed base.

    ``height`` (m), ``bx``, ``by`` (m, section sides along x and y), ``E`` (Pa),
    ``density`` (kg/m^3).
    """

    x: float
    y: float
    height: float
    bx: float
    by: float
    E: float
    density: float

    @property
    def axial_stiffness(self) -> float:
        """``E A / h`` (N/m)."""
        return self.E * self.bx * self.by / self.height

    @property
    def rotational_stiffness(self) -> tuple[float, float]:
        """``(4 E I_y / h, 4 E I_x / h)`` (N m/rad) on the deck slopes
        ``(w_x, w_y)``."""
        i_bend_x = self.by * self.bx**3 / 12.0   # bending in the x-z plane
        i_bend_y = self.bx * self.by**3 / 12.0   # bending in the y-z plane
        return (4.0 * self.E * i_bend_x / self.height,
                4.0 * self.E * i_bend_y / self.height)

    @property
    def top_mass(self) -> float:
        """One third of the column mass (kg), lumped on the deck node."""
        return self.density * self.bx * self.by * self.height / 3.0


@dataclass(frozen=True)
class PlateGeometry:
    """Everything that determines the FE matrices (the cache key).

    Lengths in m, ``E`` in Pa, ``density`` in kg/m^3; ``mesh = (nx, ny)``
    elements; ``point_supports`` a tuple of ``(x, y)``.
    """

    length: float
    width: float
    thickness: float
    E: float
    nu: float
    density: float
    mesh: tuple[int, int]
    edges: str = "ends"
    columns: tuple[Column, ...] = ()
    point_supports: tuple[tuple[float, float], ...] = ()

    @property
    def flexural_rigidity(self) -> float:
        """``D = E t^3 / (12 (1 - nu^2))`` (N m)."""
        return self.E * self.thickness**3 / (12.0 * (1.0 - self.nu**2))

    @property
    def mass_per_area(self) -> float:
        """``rho t`` (kg/m^2)."""
        return self.density * self.thickness

    def cache_key(self) -> str:
        """sha256 of the geometry, material, mesh and cache format."""
        payload = json.dumps({"format": CACHE_FORMAT, **asdict(self)},
                             sort_keys=True, default=float)
        return hashlib.sha256(payload.encode()).hexdigest()

    def grid_lines(self) -> tuple[np.ndarray, np.ndarray]:
        """Grid line coordinates ``(xs, ys)`` (m) through every support point."""
        points = [(c.x, c.y) for c in self.columns] + list(self.point_supports)
        xs = grid_lines(self.length, self.mesh[0], [p[0] for p in points])
        ys = grid_lines(self.width, self.mesh[1], [p[1] for p in points])
        return xs, ys

    def support_rows_x(self) -> tuple[float, ...]:
        """x (m) of the end lines and of each interior support row, sorted."""
        xs = {0.0, float(self.length)}
        xs.update(round(float(c.x), 9) for c in self.columns)
        xs.update(round(float(p[0]), 9) for p in self.point_supports)
        return tuple(sorted(xs))


def grid_lines(extent: float, n_elements: int, through) -> np.ndarray:
    """Coordinates of ``n_elements + 1`` grid lines on ``[0, extent]`` (m).

    Lines pass through every coordinate in ``through``; the elements are shared
    among the segments between these break points in proportion to their
    lengths (largest remainder, at least one per segment).
    """
    breaks = np.unique(np.concatenate([[0.0, extent],
                                       np.clip(np.asarray(through, float), 0.0, extent)]))
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-9 * extent])]
    breaks[-1] = extent
    seg = np.diff(breaks)
    if n_elements < seg.size:
        raise ScenarioError(f"bridge.mesh: {n_elements} elements cannot resolve "
                            f"{seg.size} segments between supports")
    share = seg / extent * n_elements
    counts = np.maximum(np.floor(share).astype(int), 1)
    while counts.sum() > n_elements:            # too many after the minimum of 1
        counts[np.argmax(np.where(counts > 1, counts - share, -np.inf))] -= 1
    while counts.sum() < n_elements:
        counts[np.argmax(share - counts)] += 1
    parts = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(breaks[:-1], breaks[1:], counts)]
    return np.concatenate(parts + [[extent]])


# ================================================================ assembly
@dataclass
class PlateFE:
    """Assembled plate model.

    ``K``, ``M``: full stiffness (N/m etc.) and consistent mass (kg) matrices
    including column springs and masses, CSR; ``xs``, ``ys``: grid lines (m);
    ``node_dofs[i, j, k]``: global DOF of type ``k`` (u, u_x, u_y, u_xy) at node
    ``(xs[i], ys[j])``; ``constrained``: DOFs held at zero (sorted).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    xs: np.ndarray
    ys: np.ndarray
    node_dofs: np.ndarray
    constrained: np.ndarray

    @property
    def n_dofs(self) -> int:
        return self.K.shape[0]

    @property
    def free(self) -> np.ndarray:
        mask = np.ones(self.n_dofs, bool)
        mask[self.constrained] = False
        return np.flatnonzero(mask)


def node_index(lines: np.ndarray, value: float) -> int:
    """Index of the grid line at ``value`` (m); it must be one."""
    i = int(np.argmin(np.abs(lines - value)))
    if abs(lines[i] - value) > 1e-9 * max(lines[-1], 1.0):
        raise AssertionError(f"no grid line at {value}")
    return i


def _boundary_dofs(geom: PlateGeometry, node_dofs: np.ndarray) -> np.ndarray:
    """Simply supported edges: ``u = u_y = 0`` on x-lines, ``u = u_x = 0`` on y-lines."""
    dofs = [node_dofs[[0, -1], :, 0], node_dofs[[0, -1], :, 2]]
    if geom.edges == "all":
        dofs += [node_dofs[:, [0, -1], 0], node_dofs[:, [0, -1], 1]]
    return np.concatenate([d.ravel() for d in dofs])


def _support_springs(geom: PlateGeometry, xs, ys, node_dofs):
    """Diagonal stiffness (N/m, N m/rad) and mass (kg) of the columns, per DOF."""
    n = node_dofs.size
    k_diag, m_diag = np.zeros(n), np.zeros(n)
    for c in geom.columns:
        d = node_dofs[node_index(xs, c.x), node_index(ys, c.y)]
        k_rx, k_ry = c.rotational_stiffness
        k_diag[d[0]] += c.axial_stiffness
        k_diag[d[1]] += k_rx
        k_diag[d[2]] += k_ry
        m_diag[d[0]] += c.top_mass
    return k_diag, m_diag


def _assemble_plate(geom: PlateGeometry) -> PlateFE:
    """Assemble the BFS plate stiffness and consistent mass with scikit-fem."""
    from skfem import Basis, BilinearForm, ElementQuadBFS, MeshQuad
    from skfem.helpers import dd, ddot, eye, trace

    xs, ys = geom.grid_lines()
    mesh = MeshQuad.init_tensor(xs, ys)
    basis = Basis(mesh, ElementQuadBFS(), intorder=6)   # new element: V cache is per mesh
    D, nu, mu = geom.flexural_rigidity, geom.nu, geom.mass_per_area

    @BilinearForm
    def stiffness(u, v, _):
        def moments(curv):
            return (1.0 - nu) * curv + nu * eye(trace(curv), 2)
        return D * ddot(moments(dd(u)), dd(v))

    @BilinearForm
    def mass(u, v, _):
        return mu * u * v

    K = stiffness.assemble(basis).tocsr()
    M = mass.assemble(basis).tocsr()
    ix = np.rint(np.interp(mesh.p[0], xs, np.arange(xs.size))).astype(int)
    iy = np.rint(np.interp(mesh.p[1], ys, np.arange(ys.size))).astype(int)
    node_dofs = np.empty((xs.size, ys.size, 4), dtype=np.int64)
    node_dofs[ix, iy, :] = basis.nodal_dofs.T
    k_diag, m_diag = _support_springs(geom, xs, ys, node_dofs)
    K = (K + sp.diags(k_diag)).tocsr()
    M = (M + sp.diags(m_diag)).tocsr()
    points = [node_dofs[node_index(xs, x), node_index(ys, y), 0] for x, y in geom.point_supports]
    constrained = np.unique(np.concatenate([_boundary_dofs(geom, node_dofs),
                                            np.asarray(points, dtype=np.int64)]))
    return PlateFE(K, M, xs, ys, node_dofs, constrained)


def _solve_modes(fe: PlateFE, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``n_modes`` eigenpairs ``(omega (rad/s), full DOF vectors)``.

    Shift-invert Lanczos about zero; shapes scaled to ``max |w| = 1`` at the
    nodes with the largest value positive.
    """
    free = fe.free
    if n_modes >= free.size:
        raise ScenarioError(f"bridge.n_modes = {n_modes} exceeds the mesh's "
                            f"{free.size - 1} usable modes; refine bridge.mesh")
    Kf = fe.K[free][:, free].tocsc()
    Mf = fe.M[free][:, free].tocsc()
    lam, vec = sla.eigsh(Kf, k=n_modes, M=Mf, sigma=0.0, which="LM",
                         v0=np.ones(free.size))          # deterministic start
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    full = np.zeros((fe.n_dofs, n_modes))
    full[free] = vec
    w_nodes = full[fe.node_dofs[..., 0].ravel()]
    peak = w_nodes[np.argmax(np.abs(w_nodes), axis=0), np.arange(n_modes)]
    return np.sqrt(np.maximum(lam, 0.0)), full / peak


# =================================================================== cache
def cache_root() -> pathlib.Path:
    """``$VBI_CACHE_DIR`` or ``~/.cache/vbi_env``."""
    return pathlib.Path(os.environ.get("VBI_CACHE_DIR") or "~/.cache/vbi_env").expanduser()


def _cache_file(geom: PlateGeometry) -> pathlib.Path:
    return cache_root() / "plate" / f"{geom.cache_key()}.npz"


def _pack_csr(prefix: str, A: sp.csr_matrix) -> dict:
    return {f"{prefix}_data": A.data, f"{prefix}_indices": A.indices,
            f"{prefix}_indptr": A.indptr, f"{prefix}_shape": np.array(A.shape)}


def _unpack_csr(prefix: str, z) -> sp.csr_matrix:
    return sp.csr_matrix((z[f"{prefix}_data"], z[f"{prefix}_indices"], z[f"{prefix}_indptr"]),
                         shape=tuple(z[f"{prefix}_shape"]))


def _write_cache(path: pathlib.Path, fe: PlateFE, omega, vecs) -> None:
    """Atomically write the cache file; a failure only warns."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as f:
            np.savez(f, **_pack_csr("K", fe.K), **_pack_csr("M", fe.M), xs=fe.xs, ys=fe.ys,
                     node_dofs=fe.node_dofs, constrained=fe.constrained,
                     omega=omega, vecs=vecs)
        os.replace(f.name, path)
    except OSError as exc:
        warnings.warn(f"plate bridge cache not written to {path}: {exc}")


def _read_cache(path: pathlib.Path):
    """``(PlateFE, omega, vecs)`` from a cache file, or None."""
    try:
        with np.load(path) as z:
            fe = PlateFE(_unpack_csr("K", z), _unpack_csr("M", z), z["xs"], z["ys"],
                         z["node_dofs"], z["constrained"])
            return fe, z["omega"], z["vecs"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None


def plate_model(geom: PlateGeometry, n_modes: int, use_cache: bool = True):
    """FE model and lowest ``n_modes`` eigenpairs, from the disk cache if there."""
    path = _cache_file(geom)
    cached = _read_cache(path) if use_cache else None
    if cached is not None and cached[1].size >= n_modes:
        fe, omega, vecs = cached
        return fe, omega[:n_modes], vecs[:, :n_modes]
    fe = cached[0] if cached is not None else _assemble_plate(geom)
    omega, vecs = _solve_modes(fe, n_modes)
    if use_cache:
        _write_cache(path, fe, omega, vecs)
    return fe, omega, vecs


# ============================================================ evaluation
def _hermite_1d(t: np.ndarray, h: np.ndarray, order: int) -> np.ndarray:
    """Cubic Hermite basis on an element of length ``h``, local ``t in [0, 1]``.

    Returns (4, P): [value at left node, slope at left, value at right, slope
    at right] functions, differentiated ``order`` times with respect to x.
    """
    one, zero = np.ones_like(t), np.zeros_like(t)
    if order == 0:
        b = [1 - 3 * t**2 + 2 * t**3, h * (t - 2 * t**2 + t**3),
             3 * t**2 - 2 * t**3, h * (t**3 - t**2)]
    elif order == 1:
        b = [6 * t**2 - 6 * t, h * (1 - 4 * t + 3 * t**2), 6 * t - 6 * t**2, h * (3 * t**2 - 2 * t)]
    elif order == 2:
        b = [12 * t - 6, h * (6 * t - 4), 6 - 12 * t, h * (6 * t - 2)]
    elif order == 3:
        b = [12 * one, 6 * h * one, -12 * one, 6 * h * one]
    else:
        b = [zero] * 4
    return np.array(b) / h**order


def _locate(lines: np.ndarray, v: np.ndarray, side: str):
    """Element index, local coordinate and length for coordinates ``v``.

    ``side = "right"`` puts a point on a grid line into the element after it,
    ``"left"`` into the one before.
    """
    i = np.clip(np.searchsorted(lines, v, side=side) - 1, 0, lines.size - 2)
    h = lines[i + 1] - lines[i]
    return i, np.clip((v - lines[i]) / h, 0.0, 1.0), h


def evaluation_matrix(fe: PlateFE, x, y, dx: int = 0, dy: int = 0,
                      side: str = "right") -> sp.csr_matrix:
    """Sparse (P, n_dofs) matrix giving ``d^(dx+dy) w / dx^dx dy^dy`` at points.

    The BFS basis is the tensor product of 1-D cubic Hermite functions, so it
    is evaluated exactly here (any derivative order).  Points outside the deck
    (beyond a 1e-9 relative tolerance) give zero rows.
    """
    x, y = np.ravel(x).astype(float), np.ravel(y).astype(float)
    lx, ly = fe.xs[-1], fe.ys[-1]
    inside = ((x >= -1e-9 * lx) & (x <= lx * (1 + 1e-9))
              & (y >= -1e-9 * ly) & (y <= ly * (1 + 1e-9)))
    ix, tx, hx = _locate(fe.xs, x, side)
    iy, ty, hy = _locate(fe.ys, y, side)
    bx = _hermite_1d(tx, hx, dx)      # (4, P)
    by = _hermite_1d(ty, hy, dy)
    rows, cols, vals = [], [], []
    for a in (0, 1):                  # left / right node along x
        for b in (0, 1):              # lower / upper node along y
            dofs = fe.node_dofs[ix + a, iy + b]          # (P, 4)
            for k, (sx, sy) in enumerate(BFS_DOF_ORDERS):
                vals.append(bx[2 * a + sx] * by[2 * b + sy] * inside)
                cols.append(dofs[:, k])
                rows.append(np.arange(x.size))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(x.size, fe.n_dofs))


def point_functional(fe: PlateFE, x: float, y: float, terms) -> np.ndarray:
    """Dense (n_dofs,) functional ``sum c * d^(dx+dy) w`` at one point.

    ``terms``: iterable of ``(coefficient, dx, dy)``.  Averaged over the
    elements on both sides when the point is on a grid line.
    """
    total = np.zeros(fe.n_dofs)
    for side in ("left", "right"):
        for c, dx, dy in terms:
            total += 0.5 * c * evaluation_matrix(fe, [x], [y], dx, dy, side).toarray()[0]
    return total


# ================================================================= bridge
@dataclass(frozen=True)
class Support:
    """A support whose reaction can be asked for: a line / point (constrained
    ``u`` DOFs) or a column (axial spring at a node).

    A line along y (x = const) has ``y = None``; with ``edges = "all"`` the
    lines along x (y = 0, y = width) have ``x = 0`` and their ``y``, and the
    corner nodes belong to the end lines.
    """

    kind: str                 # "line" | "point" | "column"
    x: float
    y: float | None
    u_dofs: tuple = ()
    axial_stiffness: float = 0.0

    def distance(self, x: float, y: float) -> float:
        """Distance (m) of a point from the support (a line: perpendicular)."""
        if self.kind == "line":
            return abs(x - self.x) if self.y is None else abs(y - self.y)
        return math.hypot(x - self.x, y - self.y)


class PlateBridge(ModalBridge):
    """Kirchhoff plate deck on line supports, point supports and columns.

    Parameters
    ----------
    geometry : PlateGeometry
    n_modes : int
        Number of modes kept (lowest).
    damping_ratio : float or sequence
        Modal damping ratio(s); a sequence gives one per mode.
    quasi_static_correction : bool
    use_cache : bool
        Read / write the disk cache (module docstring).
    """

    def __init__(self, geometry: PlateGeometry, n_modes: int = DEFAULT_N_MODES,
                 damping_ratio=DEFAULT_DAMPING_RATIO, quasi_static_correction: bool = True,
                 use_cache: bool = True):
        self.geometry = geometry
        self.fe, self.omega, self._vecs = plate_model(geometry, n_modes, use_cache)
        self.length_m = float(geometry.length)
        self.width_m = float(geometry.width)
        self.modal_mass = np.einsum("dj,dj->j", self._vecs, self.fe.M @ self._vecs)
        self.damping_ratio = damping_array(damping_ratio, n_modes)
        self.quasi_static_correction = bool(quasi_static_correction)
        self.supports_x_m = geometry.support_rows_x()
        self._free = self.fe.free
        self._lu = None
        self._effect_vectors: dict = {}

    # ----------------------------------------------------------- helpers
    @property
    def grid_x_m(self) -> np.ndarray:
        """FE grid lines along x (m)."""
        return self.fe.xs

    @property
    def grid_y_m(self) -> np.ndarray:
        """FE grid lines along y (m)."""
        return self.fe.ys

    def _factor(self):
        """Cached sparse LU of the free-DOF stiffness."""
        if self._lu is None:
            self._lu = sla.splu(self.fe.K[self._free][:, self._free].tocsc())
        return self._lu

    def _static_solve(self, loads: np.ndarray) -> np.ndarray:
        """Full DOF response (n_dofs, k) to free-DOF loads (n_free, k).

        Solved in blocks of ``SOLVE_BLOCK`` right-hand sides: one large block
        makes SuperLU call multi-threaded BLAS, which slows the solve down 20x
        when the cores are busy (parallel crossings); small blocks do not.
        """
        lu, loads = self._factor(), np.asarray(loads, dtype=float)
        out = np.zeros((self.fe.n_dofs, loads.shape[1]))
        for lo in range(0, loads.shape[1], SOLVE_BLOCK):
            out[self._free, lo:lo + SOLVE_BLOCK] = lu.solve(loads[:, lo:lo + SOLVE_BLOCK])
        return out

    def _eval(self, x, y, dx=0, dy=0):
        return evaluation_matrix(self.fe, x, y, dx, dy)

    def nodal_masses(self, grid_x_m, grid_y_m) -> np.ndarray:
        """Lumped masses (kg) on a tensor grid, shape (nx, ny): trapezoid
        tributary areas times ``rho t`` plus each column's top mass at its
        nearest grid node (for :func:`vbi_env.bridge.modal_io.export_modes`)."""
        gx, gy = np.asarray(grid_x_m, float), np.asarray(grid_y_m, float)
        masses = np.outer(_trapezoid_weights(gx), _trapezoid_weights(gy)) * self.geometry.mass_per_area
        for c in self.geometry.columns:
            masses[np.argmin(np.abs(gx - c.x)), np.argmin(np.abs(gy - c.y))] += c.top_mass
        return masses

    def default_effects(self, lane_y_m) -> list:
        """As :meth:`ModalBridge.default_effects`, but each interior support
        moment is taken at the face of its support row on the span-1 side
        (``x - bx/2`` of the row's widest column, one element length for
        point supports): a Kirchhoff plate moment is unbounded at a point
        support, so the row's own line would give a mesh-dependent value."""
        xs, _ = self.geometry.grid_lines()
        h_x = float(np.max(np.diff(xs)))
        face: dict = {}
        for c in self.geometry.columns:
            face[round(float(c.x), 9)] = max(face.get(round(float(c.x), 9), 0.0), 0.5 * c.bx)
        for px, _py in self.geometry.point_supports:
            face.setdefault(round(float(px), 9), h_x)
        out = []
        for e in super().default_effects(lane_y_m):
            key = round(float(e.x_m), 9)
            if e.kind == "moment" and e.name.startswith("support") and key in face:
                e = Effect(e.name, e.kind, e.x_m - face[key], e.y_m)
            out.append(e)
        return out

    # -------------------------------------------------------- interface
    def mode_shapes(self, x_m, y_m) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float))
        return (self._eval(x, y) @ self._vecs).reshape(x.shape + (self.n_modes,))

    def mode_slopes(self, x_m, y_m) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float))
        return (self._eval(x, y, dx=1) @ self._vecs).reshape(x.shape + (self.n_modes,))

    def flexibility(self, xp_m, yp_m, x_m, y_m) -> np.ndarray:
        load = self._eval(x_m, y_m)[:, self._free].T.toarray()     # (n_free, S)
        response = self._static_solve(load)
        return np.asarray(self._eval(xp_m, yp_m) @ response)

    def influence(self, effect: Effect, x_m, y_m) -> np.ndarray:
        return np.asarray(self._eval(x_m, y_m) @ self._effect_vector(effect))

    def modal_effect(self, effect: Effect) -> np.ndarray:
        if effect.kind == "deflection":
            return self.mode_shapes(effect.x_m, effect.y_m)
        inertia = (self.fe.M @ self._vecs) * self.omega**2           # (n_dofs, N)
        return self._effect_vector(effect) @ inertia

    def describe(self) -> dict:
        out = super().describe()
        out.update(model="plate", element="BFS (Kirchhoff, C1 bicubic)",
                   mesh=list(self.geometry.mesh), n_dofs=int(self.fe.n_dofs),
                   supports_x_m=list(self.supports_x_m))
        return out

    # ---------------------------------------------------------- effects
    def _effect_vector(self, effect: Effect) -> np.ndarray:
        """Full-DOF vector ``z`` with ``E(f) = z . f`` for any load vector ``f``.

        ``z = K^-1 a`` on the free DOFs for an effect ``E = a . w``; for a
        support reaction it also carries the direct share of loads applied on
        the constrained DOFs.
        """
        key = (effect.kind, float(effect.x_m), float(effect.y_m))
        if key not in self._effect_vectors:
            self._effect_vectors[key] = self._build_effect_vector(effect)
        return self._effect_vectors[key]

    def _build_effect_vector(self, effect: Effect) -> np.ndarray:
        x, y = float(effect.x_m), float(effect.y_m)
        D, nu = self.geometry.flexural_rigidity, self.geometry.nu
        if effect.kind == "reaction":
            return self._reaction_vector(self._nearest_support(x, y))
        terms = {"deflection": [(1.0, 0, 0)],
                 "moment": [(-D, 2, 0), (-D * nu, 0, 2)],
                 "shear": [(-D, 3, 0), (-D, 1, 2)]}[effect.kind]
        a = point_functional(self.fe, x, y, terms)
        return self._static_solve(a[self._free, None])[:, 0]

    def _reaction_vector(self, support: Support) -> np.ndarray:
        """Up-positive reaction ``R(f) = z . f``.

        Constrained support: ``R = sum_c (f_c - (K w)_c)`` over its ``u`` DOFs,
        i.e. ``z_f = -K_ff^-1 K_fc e`` and ``z_c = e``.  Column: ``R = k_a w``.
        """
        n = self.fe.n_dofs
        if support.kind == "column":
            a = np.zeros(n)
            a[support.u_dofs[0]] = support.axial_stiffness
            return self._static_solve(a[self._free, None])[:, 0]
        e = np.zeros(n)
        e[list(support.u_dofs)] = 1.0
        z = self._static_solve(-(self.fe.K[self._free] @ e)[:, None])[:, 0]
        z[list(support.u_dofs)] = 1.0
        return z

    def supports(self) -> list[Support]:
        """Every support whose reaction :meth:`influence` can give."""
        nd, xs, ys, g = self.fe.node_dofs, self.fe.xs, self.fe.ys, self.geometry
        out = [Support("line", 0.0, None, tuple(nd[0, :, 0])),
               Support("line", self.length_m, None, tuple(nd[-1, :, 0]))]
        if g.edges == "all":   # corner nodes belong to the end lines
            out += [Support("line", 0.0, 0.0, tuple(nd[1:-1, 0, 0])),
                    Support("line", 0.0, self.width_m, tuple(nd[1:-1, -1, 0]))]
        for px, py in g.point_supports:
            out.append(Support("point", px, py, (nd[node_index(xs, px), node_index(ys, py), 0],)))
        for c in g.columns:
            out.append(Support("column", c.x, c.y, (nd[node_index(xs, c.x), node_index(ys, c.y), 0],),
                                c.axial_stiffness))
        return out

    def _nearest_support(self, x: float, y: float) -> Support:
        return min(self.supports(), key=lambda s: s.distance(x, y))


def _trapezoid_weights(lines: np.ndarray) -> np.ndarray:
    """Tributary lengths (m) of grid nodes."""
    d = np.diff(lines)
    return 0.5 * (np.concatenate([[0.0], d]) + np.concatenate([d, [0.0]]))


def damping_array(damping_ratio, n_modes: int) -> np.ndarray:
    """Damping ratio per mode from a scalar or a sequence (>= n_modes long)."""
    return np.array(damping_ratios(Where("bridge.damping_ratio"), damping_ratio, n_modes))


# ============================================================ scenario input
def resolve_data_file(name: str, base_dir: pathlib.Path) -> pathlib.Path:
    """A ``file = ...`` path: relative to ``base_dir``, else to the package's
    ``vbi_env/data`` folder (so ``"bridges/asvej.toml"`` always resolves)."""
    for root in (pathlib.Path(base_dir), DATA_DIR):
        candidate = (root / name).expanduser()
        if candidate.exists():
            return candidate
    raise ScenarioError(f"bridge.file = {name!r} not found (relative to {base_dir} or {DATA_DIR})")


def merge_bridge_file(cfg: dict, base_dir: pathlib.Path) -> dict:
    """``cfg`` with the keys of its ``file`` TOML merged in (inline keys win).

    The file holds the bridge keys at top level (columns as ``[[columns]]``)
    or inside one ``[bridge]`` table.  Unknown keys in the file raise
    :class:`ScenarioError` naming file and line.
    """
    if "file" not in cfg:
        return dict(cfg)
    path = resolve_data_file(string(Where("bridge.file"), cfg["file"]), base_dir)
    data, text = read_toml(path, "bridge.file")
    prefix = "" if set(data) == {"bridge"} else "bridge"
    w = Where("bridge", Origins.from_toml(path, text, prefix=prefix))
    if set(data) == {"bridge"}:          # keys given as a [bridge] table
        data = mapping(w, data["bridge"])
    check_keys(w, data, PLATE_KEYS - {"file"})
    return {**data, **{k: v for k, v in cfg.items() if k != "file"}}


MAX_MESH_PER_AXIS = 1000     # elements along x or y (beyond, the sparse eigensolve runs for hours)


def _on_deck(t: Table, geom: dict) -> tuple[float, float]:
    """``(x, y)`` of a column / point support, strictly inside the deck along x."""
    x, y = t.number("x"), t.number("y")
    if not 0.0 < x < geom["length"]:
        raise t.where.at("x").error(x, f"a number in (0, {geom['length']:g}) (the deck interior)")
    inside(t.where.at("y"), y, 0.0, geom["width"], "on the deck, 0 <= y <= width")
    return x, y


def _parse_column(c: Table, geom: dict) -> Column:
    x, y = _on_deck(c, geom)
    bx, by = c.numbers("section", length=2, gt=0.0)
    return Column(x, y, c.number("height", gt=0.0), bx, by, c.number("E", gt=0.0),
                  c.number("density", geom["density"], gt=0.0))


def parse_plate_config(cfg: dict, w: Where | None = None) -> tuple[PlateGeometry, dict]:
    """Validate merged plate keys -> ``(PlateGeometry, options)`` where options
    holds ``n_modes``, ``damping_ratio`` and ``quasi_static_correction``."""
    b = Table(cfg, w or Where("bridge"), PLATE_KEYS)
    b.choice("model", ("plate",), "plate")
    geom = {k: b.number(k, gt=0.0) for k in ("length", "width", "thickness", "E", "density")}
    nu = b.number("nu", ge=0.0, lt=0.5)
    mesh = b.integers("mesh", (45, 8), length=2, ge=1, le=MAX_MESH_PER_AXIS)
    edges = b.choice("edges", EDGE_KINDS, "ends")
    columns = tuple(_parse_column(c, geom) for c in b.tables("columns", COLUMN_KEYS))
    points = tuple(_on_deck(p, geom) for p in b.tables("point_supports", POINT_SUPPORT_KEYS))
    n_modes, qsc = modal_options(cfg, DEFAULT_N_MODES, b.where)
    geometry = PlateGeometry(nu=nu, mesh=mesh, edges=edges, columns=columns, point_supports=points, **geom)
    damping = damping_ratios(b.where.at("damping_ratio"), b.get("damping_ratio", DEFAULT_DAMPING_RATIO), n_modes)
    options = {"n_modes": n_modes, "quasi_static_correction": qsc, "damping_ratio": damping}
    return geometry, options


def build_plate_bridge(cfg: dict, base_dir: pathlib.Path) -> PlateBridge:
    """Build a :class:`PlateBridge` from a scenario's ``[bridge]`` table.

    ``cfg`` holds the plate keys of interface.md; ``file = "bridges/x.toml"``
    reads them from that TOML (relative to ``base_dir``, else to the package
    data folder), the inline keys overriding the file's.  Unknown keys raise
    :class:`vbi_env.errors.ScenarioError` naming the key.
    """
    geometry, options = parse_plate_config(merge_bridge_file(cfg, pathlib.Path(base_dir)))
    return PlateBridge(geometry, **options)
