"""Lowest eigenpairs of a finite element model, shared by the beam and plate sources.

Both sources solve ``K phi = omega^2 M phi`` for a few of the lowest modes of
sparse symmetric matrices (``K`` positive definite once the supports are
removed, ``M`` the consistent mass).  Shift-invert Lanczos about zero
(``scipy.sparse.linalg.eigsh(sigma=0)``) finds them from one sparse LU of
``K``: it costs a few ms, uses no multi-threaded dense BLAS (a dense ``eigh``
of the whole matrices slows down 100x when the cores are busy), and it is
more accurate for the low modes than a dense solve, whose absolute error
``~ eps * omega_max^2`` is a relative error ``eps * (omega_max / omega_1)^2``
(about 1e-8 for a beam with 60 elements per span).
"""
from __future__ import annotations

import numpy as np

__all__ = ["lowest_modes", "scale_to_unit_peak"]


def lowest_modes(K, M, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_modes`` lowest eigenpairs of ``K phi = omega^2 M phi``.

    Parameters
    ----------
    K, M : sparse or dense array, shape (n, n)
        Stiffness (positive definite) and mass (positive definite), symmetric.
    n_modes : int
        Number of modes, ``1 <= n_modes <= n``.

    Returns
    -------
    omega : ndarray, shape (n_modes,)
        Circular frequencies (rad/s), ascending.
    vecs : ndarray, shape (n, n_modes)
        M-orthogonal eigenvectors (unscaled).

    Notes
    -----
    ARPACK needs ``n_modes < n - 1``; the (tiny) remaining cases take a dense
    ``scipy.linalg.eigh``.  The Lanczos start vector is fixed, so results are
    reproducible.
    """
    # imported here: scipy costs 0.2-0.3 s, which a bridge read from the disk cache never pays
    import scipy.linalg
    import scipy.sparse as sp
    import scipy.sparse.linalg as sla

    n = K.shape[0]
    if n_modes >= n - 1:
        lam, vecs = scipy.linalg.eigh(_dense(K), _dense(M), subset_by_index=[0, n_modes - 1])
    else:
        lam, vecs = sla.eigsh(sp.csc_matrix(K), k=n_modes, M=sp.csc_matrix(M), sigma=0.0, which="LM",
                              v0=np.ones(n))
        order = np.argsort(lam)
        lam, vecs = lam[order], vecs[:, order]
    return np.sqrt(np.maximum(lam, 0.0)), vecs


#: Entries within this relative distance of the largest magnitude count as
#: ties for the sign of a mode (a symmetric mode has equal peaks).
PEAK_TIE_RTOL = 1e-6


def scale_to_unit_peak(vecs: np.ndarray, rows) -> np.ndarray:
    """``vecs`` (n, N) scaled per column so that ``max |vecs[rows]| = 1``.

    ``rows`` selects the displacement DOFs.  The sign makes the first of the
    largest-magnitude entries (ties within ``PEAK_TIE_RTOL``) positive, so two
    solvers agree on the sign of modes with several equal peaks.
    """
    w = vecs[rows]
    mag = np.abs(w)
    first = np.argmax(mag >= (1.0 - PEAK_TIE_RTOL) * mag.max(axis=0), axis=0)
    cols = np.arange(vecs.shape[1])
    return vecs / (np.sign(w[first, cols]) * mag.max(axis=0))


def _dense(A) -> np.ndarray:
    return A.toarray() if hasattr(A, "toarray") else np.asarray(A)
