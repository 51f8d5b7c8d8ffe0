"""The one bridge interface every mode source implements (docs: Theory, Bridges).

A bridge is N modes (circular frequency ``omega``, modal mass, damping ratio,
shape ``Phi_j(x, y)`` evaluable anywhere on the deck) plus static influence
functions for the output effects.  The coupled solver only ever talks to this
interface; it never asks which source (beam, plate FE, imported modes) produced
the data.

Sign conventions: deflection ``u`` and loads positive
**down**; bending moment positive **sagging**; a support reaction positive
**up** (it resists a downward load); shear positive when the part of the deck
left of the section (smaller x) is pushed up, i.e. ``V = dM/dx``.

Concrete sources subclass :class:`ModalBridge` and implement the abstract
methods; the quasi-static residuals (eq. 45 generalised) are derived here once.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..schema import EFFECT_KINDS  # noqa: F401  (the effect kinds, declared with the [[effects]] keys)


def modal_options(cfg: dict, default_n_modes: int = 3, w=None) -> tuple[int, bool]:
    """``(n_modes, quasi_static_correction)`` of a ``[bridge]`` table, checked
    (``w``: the :class:`~vbi_env.validation.Where` of the table, for messages)."""
    from ..schema import PLATE, by_name, read_key
    from ..validation import Table, Where

    b, keys = Table(cfg, w or Where("bridge")), by_name(PLATE)
    return (read_key(b, keys["n_modes"], default_n_modes),
            read_key(b, keys["quasi_static_correction"]))


@dataclass(frozen=True)
class Effect:
    """A linear output effect at a deck point.

    Attributes
    ----------
    name : str
        Label used in results and recordings.
    kind : str
        ``"deflection"`` (m, down positive), ``"moment"`` (N m for a beam,
        N m/m plate moment ``m_x`` for a plate; sagging positive),
        ``"shear"`` (N, or N/m for a plate) or ``"reaction"`` (N, up positive,
        at the support nearest to ``x``).
    x_m, y_m : float
        Position in the bridge frame (m).
    """

    name: str
    kind: str
    x_m: float
    y_m: float = 0.0

    def __post_init__(self):
        if self.kind not in EFFECT_KINDS:
            raise ValueError(f"effect kind {self.kind!r} not one of {EFFECT_KINDS}")


class ModalBridge(ABC):
    """Modal description of a bridge deck.

    Attributes (set by subclasses)
    ------------------------------
    length_m, width_m : float
        Deck extent: ``0 <= x <= length_m``, ``0 <= y <= width_m``.
    omega : ndarray, shape (N,)
        Undamped circular frequencies (rad/s), ascending.
    modal_mass : ndarray, shape (N,)
        ``M_j = Phi_j^T M Phi_j`` (kg for the shape scaling used).
    damping_ratio : ndarray, shape (N,)
        Modal damping ratios ``zeta_j`` (default 0.02).
    quasi_static_correction : bool
        If False all residuals are zero (pure truncated modal superposition).
    supports_x_m : tuple of float
        x positions of the line supports / support lines (for default effects).
    """

    length_m: float
    width_m: float
    omega: np.ndarray
    modal_mass: np.ndarray
    damping_ratio: np.ndarray
    quasi_static_correction: bool = True
    supports_x_m: tuple = ()
    #: False for sources whose response does not depend on y (beams): the
    #: solver then tabulates one line for all wheel tracks.
    lateral: bool = True

    # ------------------------------------------------------------------ sizes
    @property
    def n_modes(self) -> int:
        return int(np.size(self.omega))

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.asarray(self.omega) / (2.0 * np.pi)

    # --------------------------------------------------------- to implement
    @abstractmethod
    def mode_shapes(self, x_m, y_m) -> np.ndarray:
        """``Phi_j(x, y)``: x, y broadcastable arrays of shape S -> S + (N,)."""

    @abstractmethod
    def mode_slopes(self, x_m, y_m) -> np.ndarray:
        """``dPhi_j/dx (x, y)`` (1/m times shape units): S -> S + (N,)."""

    @abstractmethod
    def flexibility(self, xp_m, yp_m, x_m, y_m) -> np.ndarray:
        """Static influence function ``I_u(p; s)`` (m/N).

        Deflection (down) at points p, shape (P,), due to a unit downward force
        at load points s, shape (S,): returns (P, S).
        """

    @abstractmethod
    def influence(self, effect: Effect, x_m, y_m) -> np.ndarray:
        """Static influence function ``I_E(s)`` of ``effect`` for unit downward
        forces at load points s, shape (S,) -> (S,)."""

    @abstractmethod
    def modal_effect(self, effect: Effect) -> np.ndarray:
        """``E_j``: the effect produced by mode j's inertia loads
        ``omega_j^2 m Phi_j`` (Kirkegaard et al. 1997, eq. 53 generalised), shape (N,).
        For a deflection this is exactly ``Phi_j(p)``."""

    def residual_cache_payload(self) -> dict | None:
        """The disk-cache key of the bridge's sampled residual modes
        (:func:`vbi_env.coupling.system.residual_modes`), or None: not cached
        on disk (a bridge whose modes are not themselves cached)."""
        return None

    # ---------------------------------------------------------- derived
    def _modal_static_weight(self) -> np.ndarray:
        """``1 / (omega_j^2 M_j)``, shape (N,)."""
        return 1.0 / (np.asarray(self.omega) ** 2 * np.asarray(self.modal_mass))

    def residual_flexibility(self, xp_m, yp_m, x_m, y_m) -> np.ndarray:
        """Quasi-static correction of the deflection, eq. 45 (m/N), (P, S)."""
        flex = self.flexibility(xp_m, yp_m, x_m, y_m)
        if not self.quasi_static_correction:
            return np.zeros_like(flex)
        phi_p = self.mode_shapes(np.asarray(xp_m), np.asarray(yp_m))
        phi_s = self.mode_shapes(np.asarray(x_m), np.asarray(y_m))
        return flex - np.einsum("pj,j,sj->ps", phi_p, self._modal_static_weight(), phi_s)

    def residual_influence(self, effect: Effect, x_m, y_m) -> np.ndarray:
        """``R_E(s) = I_E(s) - sum_j E_j Phi_j(s) / (omega_j^2 M_j)``, (S,)."""
        infl = self.influence(effect, x_m, y_m)
        if not self.quasi_static_correction:
            return np.zeros_like(infl)
        phi_s = self.mode_shapes(np.asarray(x_m), np.asarray(y_m))
        return infl - phi_s @ (self.modal_effect(effect) * self._modal_static_weight())

    def default_effects(self, lane_y_m) -> list[Effect]:
        """The default effects: deflection and moment at each span
        midpoint and moment over each interior support, on each lane centre
        line ``lane_y_m`` (iterable of y positions; one set for sources whose
        response does not depend on y)."""
        sup = sorted(self.supports_x_m) or [0.0, self.length_m]
        effects = []
        lanes = sorted(set(round(float(y), 6) for y in lane_y_m)) or [self.width_m / 2]
        if not self.lateral:                       # the response does not depend on y
            lanes = lanes[:1]
        for lane_index, y in enumerate(lanes):
            tag = "" if len(lanes) == 1 else f"_lane{lane_index + 1}"
            for k, (a, b) in enumerate(zip(sup[:-1], sup[1:]), start=1):
                mid = 0.5 * (a + b)
                effects.append(Effect(f"span{k}_mid_deflection{tag}", "deflection", mid, y))
                effects.append(Effect(f"span{k}_mid_moment{tag}", "moment", mid, y))
            for k, xs in enumerate(sup[1:-1], start=1):
                effects.append(Effect(f"support{k}_moment{tag}", "moment", xs, y))
        return effects

    def describe(self) -> dict:
        """Summary for CLI output."""
        return {
            "n_modes": self.n_modes,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "modal_masses": [float(m) for m in self.modal_mass],
            "damping_ratio": [float(z) for z in self.damping_ratio],
        }
