"""Superposition screening (``vbi search --method screen``).

The bridge is linear and the vehicles interact only through it, so the
effect histories of a crossing with several vehicles are close to the sum of
the single-vehicle histories, each shifted by its entry time.  Screening
runs ONE single-vehicle crossing per speed level of each vehicle (batched,
with histories), then evaluates every combination of speed levels and entry
times on a fine grid by shifted sums (numpy, no integration), and finally
runs the best screened candidates coupled.

Exactness: the static histories superpose exactly (they depend only on the
wheel positions); the dynamic ones exactly for force vehicles (no
interaction), approximately for sprung vehicles (each vehicle feels the
bridge motion the others cause: heavy interaction, lift-off and friction
stick-slip break superposition).  Alignment: entry times are snapped to
whole solver steps, so shifting is exact on the step grid; the single runs
are interpolated linearly onto that grid from their own start time.

The search space must consist of vehicle speeds (``vehicles.<i>.speed_kmh``)
and entry times (``vehicles.<i>.entry_time``); anything else is refused.
"""
from __future__ import annotations

import copy
import itertools
import re
import time
from dataclasses import dataclass

import numpy as np

from ..effects.daf import daf, peak_ratio, signed_extremes
from ..errors import ScenarioError
from ..scenario import Scenario, scenario_from_dict
from ..simulation import assemble, simulate_batch
from .space import SearchSpace, get_bridge, shared_bridges

__all__ = ["ScreenGrid", "SingleHistories", "Extremes", "Screened", "screen_grid", "single_histories",
           "combo_extremes", "objective_of", "screen_all", "fine_landscape", "top_local_maxima", "grid_params", "screen_search",
           "pattern_refine", "space_axes", "grid_spacing"]

_KEY = re.compile(r"^vehicles\.(\d+)\.(speed_kmh|entry_time)$")

#: Screening sample stride (solver steps) of the coarse pass over the full grid.
COARSE_STRIDE = 10
#: Combinations re-screened at full time resolution (stride 1) before verification.
FINE_CANDIDATES = 2000
#: Entry times per keyed vehicle on the screening grid (the method's default).
DEFAULT_OFFSETS = 201
#: Most single-vehicle runs the method spends, whatever the budget.
MAX_SINGLES = 160


@dataclass(frozen=True)
class ScreenGrid:
    """The screening grid: per vehicle its speed levels (km/h) and entry
    times (s, whole multiples of the solver step)."""

    speeds_kmh: tuple
    entries_s: tuple

    @property
    def n_vehicles(self) -> int:
        return len(self.speeds_kmh)

    @property
    def shape(self) -> tuple:
        """(levels of vehicle 0, ..., entries of vehicle 0, ...)."""
        return tuple(len(s) for s in self.speeds_kmh) + tuple(len(e) for e in self.entries_s)


@dataclass(frozen=True)
class SingleHistories:
    """One vehicle's single crossings, one per speed level, sampled every
    solver step from its front axle's entry (index 0 = entry, zero before).

    ``effect_dyn``, ``effect_static``: (levels, samples, effects);
    ``n_nominal``: (levels,) samples up to ``free_vibration`` after it leaves
    (the end of a crossing); the arrays run longer so a later vehicle's
    crossing can see this one's free vibration.
    """

    effect_dyn: np.ndarray
    effect_static: np.ndarray
    n_nominal: np.ndarray
    lift_off: np.ndarray

    def channels(self, level: int, dtype=np.float64) -> np.ndarray:
        """Dynamic then static histories of one level, (2E, n)."""
        return np.concatenate([self.effect_dyn[level].T, self.effect_static[level].T]).astype(dtype)


@dataclass(frozen=True)
class Extremes:
    """Running extremes of the effects, (combinations, effects)."""

    dyn_max: np.ndarray
    dyn_min: np.ndarray
    st_max: np.ndarray
    st_min: np.ndarray


@dataclass(frozen=True)
class Screened:
    """Outcome of :func:`screen_all`: the screened objectives over the whole
    grid (name -> array of shape :attr:`ScreenGrid.shape`; the first is the
    search's), the grid, the single histories and the wall time (s)."""

    objectives: dict
    grid: ScreenGrid
    singles: list
    wall_s: float

    @property
    def objective(self) -> np.ndarray:
        return next(iter(self.objectives.values()))


# ----------------------------------------------------------------- the space
def space_axes(space: SearchSpace, n_vehicles: int) -> dict:
    """``{(vehicle, "speed_kmh"|"entry_time"): index into space.keys}``;
    raises ScenarioError for a key superposition cannot screen."""
    axes = {}
    for j, key in enumerate(space.keys):
        m = _KEY.match(key)
        if m is None or int(m.group(1)) >= n_vehicles:
            raise ScenarioError(f"--method screen searches vehicle speeds and entry times only "
                                f"(vehicles.<i>.speed_kmh, vehicles.<i>.entry_time); search.params has {key!r}")
        axes[(int(m.group(1)), m.group(2))] = j
    return axes


def screen_grid(base: Scenario, space: SearchSpace, n_levels, n_offsets: int = DEFAULT_OFFSETS,
                jitter: float = 0.0) -> ScreenGrid:
    """The grid: ``n_levels[v]`` speeds for every vehicle whose speed is
    searched (else its base speed), ``n_offsets`` entry times for every
    vehicle whose entry is searched (else its base entry), bounds included;
    ``jitter`` in [0, 1) shifts the interior points by that fraction of a
    cell (different seeds screen different grids).  Entry times are rounded
    to whole solver steps."""
    axes = space_axes(space, len(base.vehicles))
    dt = base.dt_s
    speeds, entries = [], []
    for v, veh in enumerate(base.vehicles):
        j = axes.get((v, "speed_kmh"))
        speeds.append(np.array([veh.speed_mps * 3.6]) if j is None
                      else _axis(space.low[j], space.high[j], int(n_levels[v]), jitter))
        j = axes.get((v, "entry_time"))
        e = np.array([veh.entry_time_s]) if j is None else _axis(space.low[j], space.high[j], n_offsets, jitter)
        e = np.round(e / dt) * dt
        entries.append(np.unique(np.clip(e, *(space.low[j], space.high[j]) if j is not None else (e[0], e[0]))))
    return ScreenGrid(tuple(speeds), tuple(entries))


def _axis(low: float, high: float, n: int, jitter: float) -> np.ndarray:
    if n <= 1:
        return np.array([0.5 * (low + high)])
    u = np.linspace(0.0, 1.0, n)
    u[1:-1] = np.clip(u[1:-1] + jitter / (n - 1), 0.0, 1.0)
    return low + u * (high - low)


def grid_params(space: SearchSpace, base: Scenario, grid: ScreenGrid, index) -> np.ndarray:
    """Physical parameters (space.keys order) of the grid point ``index``
    (a tuple over :attr:`ScreenGrid.shape`)."""
    axes = space_axes(space, len(base.vehicles))
    nv = grid.n_vehicles
    x = np.empty(space.dim)
    for (v, what), j in axes.items():
        x[j] = grid.speeds_kmh[v][index[v]] if what == "speed_kmh" else grid.entries_s[v][index[nv + v]]
    return x


# -------------------------------------------------------- single crossings
def single_vehicle_scenario(base: Scenario, v: int, speed_kmh: float, extra_free_s: float) -> Scenario:
    """Vehicle ``v`` of ``base`` crossing alone at ``speed_kmh``, entering at
    t = 0, with the base scenario's effects pinned (the defaults depend on
    the lanes of all vehicles) and ``extra_free_s`` more free vibration."""
    raw = copy.deepcopy(base.raw)
    veh = dict(raw["vehicles"][v])
    veh.pop("speed_mps", None)
    veh.update(speed_kmh=float(speed_kmh), entry_time=0.0)
    raw["vehicles"] = [veh]
    system = assemble([base], bridge=get_bridge(base))
    raw["effects"] = [{"name": e.name, "kind": e.kind, "x": e.x_m, "y": e.y_m} for e in system.effects]
    raw["free_vibration"] = base.free_vibration_s + float(extra_free_s)
    search = {k: val for k, val in raw.get("search", {}).items() if k != "params"}
    if base.search.reference_static:
        search["reference_static"] = dict(base.search.reference_static)
    raw["search"] = search
    raw["name"] = f"{base.name}-single{v}-{speed_kmh:.3f}kmh"
    return scenario_from_dict(raw, base_dir=base.base_dir, source=base.source)


def entry_span_s(grid: ScreenGrid) -> float:
    """Spread (s) of the entry times on the grid."""
    lo = min(e.min() for e in grid.entries_s)
    hi = max(e.max() for e in grid.entries_s)
    return float(hi - lo)


def single_histories(base: Scenario, grid: ScreenGrid, bridges: dict | None = None,
                     backend: str = "cpu") -> tuple[list, list]:
    """Simulate every vehicle alone at every speed level of ``grid`` (one
    batched :func:`simulate_batch` call on ``backend``, histories recorded); returns
    ``(singles, results)``: one :class:`SingleHistories` per vehicle and the
    flat list of :class:`~vbi_env.simulation.Result` (vehicle-major)."""
    extra = entry_span_s(grid) + 0.5
    scenarios = [single_vehicle_scenario(base, v, s, extra)
                 for v in range(grid.n_vehicles) for s in grid.speeds_kmh[v]]
    results = simulate_batch(scenarios, record_history=True, bridges=shared_bridges() if bridges is None else bridges,
                             backend=backend)
    dt = base.dt_s
    singles, k = [], 0
    for v in range(grid.n_vehicles):
        rows = results[k:k + len(grid.speeds_kmh[v])]
        k += len(rows)
        n = max(int(np.ceil(r.history["time_s"][-1] / dt - 1e-9)) + 1 for r in rows)
        t_rel = np.arange(n) * dt
        dyn = np.stack([_resample(r.history["time_s"], r.history["effect_dyn"], t_rel) for r in rows])
        st = np.stack([_resample(r.history["time_s"], r.history["effect_static"], t_rel) for r in rows])
        nominal = np.array([int(np.ceil((r.history["time_s"][-1] - extra) / dt - 1e-9)) + 1 for r in rows])
        singles.append(SingleHistories(dyn, st, nominal, np.array([r.lift_off for r in rows])))
    return singles, results


def _resample(time_s, values, t_new):
    """Linear interpolation of (n, E) ``values`` onto ``t_new``; zero before
    the first and after the last sample."""
    out = np.empty((t_new.size, values.shape[1]))
    for e in range(values.shape[1]):
        out[:, e] = np.interp(t_new, time_s, values[:, e], left=0.0, right=0.0)
    return out


# ------------------------------------------------------------ shifted sums
def combo_extremes(singles: list, grid: ScreenGrid, levels, entry_idx, dt_s: float, stride: int = 1) -> Extremes:
    """Extremes of the shifted sums for one tuple of speed levels and many
    tuples of entry times.

    Parameters
    ----------
    singles : list of SingleHistories
        One per vehicle (:func:`single_histories`).
    grid : ScreenGrid
    levels : sequence of int, (nv,)
        Speed level of every vehicle.
    entry_idx : int array, (C, nv)
        Entry-time index of every vehicle for each of C combinations.
    dt_s : float
        Solver step (s); entry times are whole multiples of it.
    stride : int
        Sample every ``stride``-th solver step (1: the full resolution).

    Returns
    -------
    Extremes
        (C, E) maxima and minima of the summed dynamic and static effects
        over each combination's crossing (first entry to ``free_vibration``
        after the last vehicle leaves).
    """
    entry_idx = np.atleast_2d(np.asarray(entry_idx, dtype=np.int64))
    C, nv = entry_idx.shape
    m = np.stack([np.rint(grid.entries_s[v][entry_idx[:, v]] / dt_s).astype(np.int64) for v in range(nv)], 1)
    n_nom = np.array([singles[v].n_nominal[levels[v]] for v in range(nv)])
    end = (m + n_nom[None, :]).max(axis=1)                      # (C,) fine index of each crossing's end
    k = np.arange(m.min(), end.max(), stride)                   # sampled fine indices (absolute)
    rows = max(1, int(CHUNK_ELEMENTS // max(k.size, 1)))
    parts = [_chunk_extremes(singles, levels, m[lo:lo + rows], end[lo:lo + rows], k) for lo in range(0, C, rows)]
    return Extremes(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("dyn_max", "dyn_min", "st_max", "st_min")))


#: Samples x combinations held at once by :func:`combo_extremes` (memory bound).
CHUNK_ELEMENTS = 400_000


def _chunk_extremes(singles, levels, m, end, k) -> Extremes:
    """:func:`combo_extremes` for one chunk: ``m`` (C, nv) entry shifts and
    ``end`` (C,) crossing ends in solver steps, ``k`` the sampled steps (a
    regular grid).  Each vehicle's shifted history is a strided window of
    its zero-padded history, gathered as (2E, C, T) (time last: the
    reductions run over contiguous memory)."""
    stride = int(k[1] - k[0]) if k.size > 1 else 1
    T = k.size
    total = None
    for v in range(m.shape[1]):
        hist = singles[v].channels(levels[v], np.float32 if stride > 1 else np.float64)   # (2E, n)
        shifts, rows = np.unique(m[:, v], return_inverse=True)
        first = k[0] - shifts                                   # (S,) history index of the first sample
        pad_lo = max(0, -int(first.min()))
        pad_hi = max(0, int(first.max()) + (T - 1) * stride + 1 - hist.shape[1])
        padded = np.pad(hist, ((0, 0), (pad_lo, pad_hi)))
        start = first[rows.reshape(-1)] + pad_lo                # (C or 1,) padded index of each row's first sample
        part = np.empty((hist.shape[0], start.size, T), hist.dtype)
        for r in np.unique(start % stride):                     # one contiguous decimated copy per residue
            sel = np.flatnonzero(start % stride == r)
            windows = np.lib.stride_tricks.sliding_window_view(padded[:, r::stride], T, axis=1)
            part[:, sel] = windows[:, (start[sel] - r) // stride]
        total = part if total is None else total + part
    total *= (k[None, :] < end[:, None])[None]                  # after the crossing's end: zero (as at its start)
    hi = total.max(axis=2)                                      # (2E, C)
    lo = total.min(axis=2)
    E = hi.shape[0] // 2
    return Extremes(hi[:E].T, lo[:E].T, hi[E:].T, lo[E:].T)


def objective_of(ext: Extremes, objective: str, reference: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """The search objective of each combination:
    ``daf`` = dynamic extreme / static extreme with the static extreme's
    sign, ``peak`` = dynamic extreme / the fixed reference; max over the
    ``chosen`` effects (boolean mask), NaN parts ignored; (C,)."""
    if objective == "peak":
        parts = peak_ratio(ext.dyn_max, ext.dyn_min, reference[None, :])
    else:
        st, dyn = signed_extremes(ext.dyn_max, ext.dyn_min, ext.st_max, ext.st_min)
        parts = daf(st, dyn)
    parts = np.where(np.isfinite(parts), parts, -np.inf)[:, chosen]
    return parts.max(axis=1)


def effect_selection(base: Scenario, space: SearchSpace) -> tuple[np.ndarray, np.ndarray]:
    """(reference static extreme per effect, mask of the effects the objective looks at)."""
    system = assemble([base], bridge=get_bridge(base))
    names = [e.name for e in system.effects]
    ref = base.search.reference_static or {}
    reference = np.array([float(ref.get(n, np.nan)) for n in names])
    chosen = np.array([not space.effects or n in space.effects for n in names])
    return reference, chosen


def screen_all(base: Scenario, space: SearchSpace, grid: ScreenGrid, singles: list | None = None,
               stride: int = COARSE_STRIDE, objectives: tuple | None = None) -> Screened:
    """Screened objectives at every point of ``grid`` (sampling every
    ``stride`` solver steps), looping over the speed-level tuples and
    vectorised over all entry-time tuples.  ``singles`` None: simulated
    here.  ``objectives`` (names, "daf" / "peak"; all from the same shifted
    sums) None: the space's."""
    start = time.perf_counter()
    if singles is None:
        singles, _ = single_histories(base, grid)
    reference, chosen = effect_selection(base, space)
    objectives = tuple(objectives or (space.objective,))
    nv = grid.n_vehicles
    entry_idx = np.array(list(itertools.product(*(range(len(e)) for e in grid.entries_s))), dtype=np.int64)
    out = {name: np.empty(grid.shape) for name in objectives}
    for levels in itertools.product(*(range(len(s)) for s in grid.speeds_kmh)):
        ext = combo_extremes(singles, grid, levels, entry_idx, base.dt_s, stride)
        for name in objectives:
            out[name][levels] = objective_of(ext, name, reference, chosen).reshape(grid.shape[nv:])
    return Screened(out, grid, singles, time.perf_counter() - start)


def rescreen(base: Scenario, space: SearchSpace, screened: Screened, indices, objective: str | None = None,
             stride: int = 1) -> np.ndarray:
    """Screened objective of the grid points ``indices`` (K, ndim) at
    ``stride`` (default the full time resolution); (K,)."""
    indices = np.atleast_2d(np.asarray(indices, dtype=np.int64))
    nv = screened.grid.n_vehicles
    reference, chosen = effect_selection(base, space)
    out = np.empty(len(indices))
    groups: dict = {}
    for r, idx in enumerate(indices):
        groups.setdefault(tuple(idx[:nv]), []).append(r)
    for levels, rows in groups.items():
        ext = combo_extremes(screened.singles, screened.grid, levels, indices[rows, nv:], base.dt_s, stride)
        out[rows] = objective_of(ext, objective or space.objective, reference, chosen)
    return out


def fine_landscape(base: Scenario, space: SearchSpace, screened: Screened, objective: str | None = None,
                   n_points: int = FINE_CANDIDATES, n_peaks: int = 200) -> np.ndarray:
    """The grid with the full-resolution screened objective at the ``n_points``
    best coarse points and the ``n_peaks`` best coarse local maxima (so every
    distinct basin keeps a representative), -inf elsewhere."""
    coarse = screened.objectives[objective or space.objective]
    idx = np.unique(np.concatenate([top_points(coarse, n_points), top_local_maxima(coarse, n_peaks)]), axis=0)
    fine = np.full(coarse.shape, -np.inf)
    fine[tuple(idx.T)] = rescreen(base, space, screened, idx, objective=objective)
    return fine


def top_local_maxima(values: np.ndarray, n: int) -> np.ndarray:
    """Indices (n', ndim) of the ``n`` best local maxima of ``values`` (a
    point no smaller than its 3^ndim neighbours), best first: distinct
    candidates rather than n neighbours of one peak."""
    from scipy.ndimage import maximum_filter

    v = np.where(np.isfinite(values), values, -np.inf)
    peaks = np.flatnonzero((v == maximum_filter(v, size=3, mode="nearest")) & np.isfinite(v))
    order = peaks[np.argsort(-v.flat[peaks], kind="stable")][:n]
    return np.stack(np.unravel_index(order, values.shape), axis=1)


def top_points(values: np.ndarray, n: int) -> np.ndarray:
    """Indices (n', ndim) of the ``n`` largest values, best first."""
    flat = np.where(np.isfinite(values), values, -np.inf).ravel()
    n = min(n, flat.size)
    part = np.argpartition(-flat, n - 1)[:n]
    order = part[np.argsort(-flat[part], kind="stable")]
    return np.stack(np.unravel_index(order, values.shape), axis=1)


# -------------------------------------------------------- local refinement
def pattern_refine(evaluate, x0: np.ndarray, f0: float, low: np.ndarray, high: np.ndarray, step: np.ndarray,
                   min_step: np.ndarray, max_evals: int) -> tuple[np.ndarray, float, list]:
    """Batched compass search (maximisation) on coupled runs: evaluate the
    2d axis neighbours and the 2^d corners at ``step`` around the best point
    (one batch), move to the best if it improves, else halve the step; stop
    when every step is below ``min_step`` or after ``max_evals`` evaluations.
    ``evaluate(X) -> objectives`` (may return fewer when a budget ends).

    Returns ``(x_best, f_best, history)``, history one dict per round
    ``{evals, best, step}``.
    """
    x, f = np.asarray(x0, float), float(f0)
    step = np.asarray(step, float).copy()
    d = x.size
    dirs = np.concatenate([np.eye(d), -np.eye(d), np.array(list(itertools.product((-1.0, 1.0), repeat=d)))])
    evals, history = 0, []
    while evals < max_evals and np.any(step >= min_step):
        X = np.unique(np.clip(x + dirs * step, low, high), axis=0)
        X = X[np.any(np.abs(X - x) > 1e-12, axis=1)][: max_evals - evals]
        if not len(X):
            step = step / 2
            continue
        got = np.asarray(evaluate(X), float)
        evals += len(got)
        if got.size and got.max() > f:
            x, f = X[int(np.argmax(got))], float(got.max())
        else:
            step = step / 2
        history.append({"evals": evals, "best": f, "step": step.tolist(), "x": x.tolist()})
        if got.size < len(X):
            break
    return x, f, history


# --------------------------------------------------------------- the method
def allocate_levels(space: SearchSpace, base: Scenario, n_singles: int) -> list:
    """Speed levels per vehicle for ``n_singles`` single runs, shared in
    proportion to the searched speed ranges (at least 2 per searched speed)."""
    axes = space_axes(space, len(base.vehicles))
    ranges = {v: space.high[j] - space.low[j] for (v, what), j in axes.items() if what == "speed_kmh"}
    levels = [1] * len(base.vehicles)
    if not ranges:
        return levels
    free = n_singles - (len(base.vehicles) - len(ranges))
    total = sum(ranges.values())
    for v, r in ranges.items():
        levels[v] = max(2, int(free * r / total))
    return levels


def screen_search(rec, seed: int, n_offsets: int = DEFAULT_OFFSETS):
    """The ``screen`` method: single runs (half the budget, at most
    :data:`MAX_SINGLES`), the full grid screened coarsely, the best
    :data:`FINE_CANDIDATES` re-screened at full resolution, their best
    distinct local maxima run coupled (up to 50), then any budget left spent
    on batched compass searches (:func:`pattern_refine`) around the coupled
    candidates, best first.  Single runs are recorded as auxiliary history
    rows (they count toward the budget, never become the best; their
    wall time includes the screening).  ``seed`` jitters the grid (0: the
    bounds-aligned grid)."""
    base, space = rec.base, rec.space
    nv = len(base.vehicles)
    if rec.budget < nv + 1:
        raise ScenarioError(f"--method screen needs a budget of at least {nv + 1} crossings "
                            f"(one single-vehicle run per vehicle and one verification)")
    t0 = time.perf_counter()
    n_singles = min(MAX_SINGLES, max(nv, rec.budget // 2))
    jitter = float(np.random.default_rng(seed).random()) if seed else 0.0
    grid = screen_grid(base, space, allocate_levels(space, base, n_singles), n_offsets, jitter)
    singles, results = single_histories(base, grid, rec.bridges, getattr(rec.executor, "backend", "cpu"))
    screened = screen_all(base, space, grid, singles)
    fine = fine_landscape(base, space, screened)
    cand = top_local_maxima(fine, min(50, rec.budget - len(results)))
    per_run = (time.perf_counter() - t0) / len(results)
    k = 0
    for v in range(nv):
        for s in grid.speeds_kmh[v]:
            rec.record_auxiliary(single_params(space, base, v, s), _single_info(results[k]), per_run)
            k += 1
    X = np.stack([grid_params(space, base, grid, tuple(i)) for i in cand])
    infos = rec(X)
    errors = [(info["objective"] - fine[tuple(i)]) / info["objective"] for info, i in zip(infos, cand)]
    rec.notes["screen"] = {"singles": len(results), "grid_shape": list(grid.shape), "screen_wall_s": screened.wall_s,
                           "verified": len(infos), "screen_rel_error": [-e for e in errors],
                           "screen_rel_error_median": float(np.median(np.abs(errors))) if errors else None}
    cell = grid_spacing(grid, space, base)

    def evaluate(Xr):
        return [g["objective"] for g in rec(Xr)] if not rec.done else []

    for j in sorted(range(len(infos)), key=lambda j: -infos[j]["objective"]):
        if rec.done:
            break
        pattern_refine(evaluate, X[j], infos[j]["objective"], space.low, space.high, cell / 2,
                       np.maximum(cell / 64, base.dt_s), rec.remaining)


def grid_spacing(grid: ScreenGrid, space: SearchSpace, base: Scenario) -> np.ndarray:
    """Grid spacing of every search parameter (km/h or s), (d,)."""
    out = np.empty(space.dim)
    for (v, what), j in space_axes(space, len(base.vehicles)).items():
        axis = grid.speeds_kmh[v] if what == "speed_kmh" else grid.entries_s[v]
        out[j] = np.max(np.diff(axis)) if axis.size > 1 else space.high[j] - space.low[j]
    return out


def single_params(space: SearchSpace, base: Scenario, v: int, speed_kmh: float) -> np.ndarray:
    """History parameters of a single-vehicle run: the base values with
    vehicle ``v``'s speed set (entry times as in the base)."""
    axes = space_axes(space, len(base.vehicles))
    x = np.empty(space.dim)
    for (u, what), j in axes.items():
        veh = base.vehicles[u]
        x[j] = (speed_kmh if u == v else veh.speed_mps * 3.6) if what == "speed_kmh" else veh.entry_time_s
    return x


def _single_info(result) -> dict:
    return {"objective": float("-inf"), "objective_name": result.objective_name, "daf": result.daf_max,
            "peak": result.peak, "single_vehicle": result.scenario.name, "single_objective": result.objective,
            "lift_off": bool(result.lift_off), "auxiliary": True}
