"""Monte Carlo statistics of the dynamic amplification (``vbi stats``).

>>> out = monte_carlo("asvej_beam_rough", runs=200, seed=1,
...                   vary=["vehicles.0.speed_kmh=uniform(50,80)"], out_dir="mc")
>>> out.daf_max["p95"], out.daf_max["p95_ci"], out.daf_max["characteristic"]["value"]

A driver, no physics: each run is the scenario with its own draws
(:func:`vbi_env.scenario.with_overrides`); the runs go through
:func:`vbi_env.simulate_batch` in chunks, and the per-run results are
summarised with scipy.stats.

Randomness.  The seed is the root of a :class:`numpy.random.SeedSequence`
tree.  Run ``k`` owns the child ``SeedSequence(seed, spawn_key=(k,))``; its
child 0 draws the ``--vary`` values (``numpy.random.default_rng``, in the
order the keys are given), its child 1 the ISO 8608 road seed.  So run
``k``'s values depend on nothing but ``seed`` and ``k``: not on the chunk
size, not on an interruption and resumption, not on the other runs.  Every
run on an ``iso8608`` road gets its own road (``road.seed`` set to the
derived seed) unless the user fixes the road on purpose (``fixed_road``
/ ``--fixed-road``, the scenario's ``road.seed`` is then used for every run)
or varies ``road.seed`` itself.

Distributions (``KEY=DIST``): ``uniform(a,b)`` on [a, b]; ``normal(m,s)``
with mean m and standard deviation s; ``truncnormal(m,s,a,b)``: the normal
(m, s) truncated to [a, b] (m, s are the parameters of the untruncated
normal); ``lognormal(m,s)``: exp(X) with X normal (m, s) - m and s are the
mean and standard deviation of the **underlying normal** (log of the value),
not of the value; ``choice(a,b,...)``: one of the listed values (TOML
values, bare words are strings: ``road.class=choice(A,B,C)``), equally likely.

Statistics.  A stats object has ``n`` (finite values), ``mean``, ``std``
(``ddof = 1``), ``p05, p50, p95, p99`` (``numpy.percentile``, linear),
``p95_ci``: the 95 % percentile-bootstrap interval of p95
(:func:`scipy.stats.bootstrap`, 999 resamples, a generator seeded from the
study seed), and ``characteristic``: a Gumbel (maxima) fit
(:func:`scipy.stats.gumbel_r.fit`, maximum likelihood) of the per-run values -
each run's DAF or dynamic extreme is a maximum over one crossing - and the
value exceeded with probability 5 % per crossing (return period 20
crossings; ``gumbel_r.ppf(0.95)``).  Effects whose values are negative (the
median's sign) are fitted on their magnitudes and the value is returned with
its sign.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import pathlib
import re
import sys
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import ScenarioError
from .io import atomic_write_text
from .scenario import Scenario, load_scenario, parse_value, rejected_value, typed_value, with_overrides
from .validation import Where, dotted_key, integer, number

__all__ = ["Distribution", "Vary", "CodeAllowance", "CODE_ALLOWANCES", "StatsResult", "parse_dist", "parse_vary",
           "road_seed", "draw_run", "run_overrides", "describe", "gumbel_characteristic", "convergence",
           "monte_carlo", "plot_stats"]

#: exceedance probability per crossing of the characteristic value (return period 1 / p crossings)
CHARACTERISTIC_EXCEEDANCE = 0.05
#: bootstrap resamples of each confidence interval
N_BOOTSTRAP = 999
#: confidence level of ``p95_ci`` and of the convergence bands
CONFIDENCE = 0.95
#: spawn-key entry of the bootstrap stream (a child of the seed no run uses)
BOOTSTRAP_STREAM = 2**31 - 1
#: checkpoints (numbers of runs) of the convergence curves
N_CHECKPOINTS = 24
RUNS_CSV = "runs.csv"
META_JSON = "stats_meta.json"

#: exp() of more overflows a float: lognormal(m, s) needs |m| + 10 s below it
MAX_LOG_ARGUMENT = 700.0
#: number of parameters of each continuous distribution
_ARITY = {"uniform": 2, "normal": 2, "truncnormal": 4, "lognormal": 2}


# ------------------------------------------------------------ distributions
@dataclass(frozen=True)
class Distribution:
    """A parsed ``DIST``: ``kind`` one of uniform, normal, truncnormal,
    lognormal, choice; ``args`` its parameters (for choice: the values)."""

    kind: str
    args: tuple
    text: str

    @cached_property
    def frozen(self):
        """The scipy.stats frozen distribution (None for ``choice``)."""
        import scipy.stats as st

        a = self.args
        if self.kind == "uniform":
            return st.uniform(loc=a[0], scale=a[1] - a[0])
        if self.kind == "normal":
            return st.norm(loc=a[0], scale=a[1])
        if self.kind == "truncnormal":
            m, s, lo, hi = a
            return st.truncnorm((lo - m) / s, (hi - m) / s, loc=m, scale=s)
        if self.kind == "lognormal":
            return st.lognorm(s=a[1], scale=math.exp(a[0]))
        return None

    def draw(self, rng: np.random.Generator):
        """One value drawn with ``rng``."""
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        return float(self.frozen.rvs(random_state=rng))


@dataclass(frozen=True)
class Vary:
    """``--vary KEY=DIST``: a dotted scenario key and its distribution."""

    key: str
    dist: Distribution


def _split_args(inner: str) -> list[str]:
    """Split on commas outside quotes and brackets."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in inner:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
            continue
        cur += ch
    parts.append(cur.strip())
    return parts


def parse_dist(text: str, where: str = "--vary") -> Distribution:
    """``"truncnormal(39400, 4000, 30000, 46000)"`` -> :class:`Distribution`.

    Strict: a known name, the right number of finite numbers, ``a < b`` for
    uniform and truncnormal bounds, ``s > 0``; else ScenarioError naming the text.
    """
    m = re.fullmatch(r"\s*([a-z]+)\s*\((.*)\)\s*", str(text), re.S)
    if not m:
        raise ScenarioError(f"{where}: {text!r} is not a distribution "
                            "(uniform(a,b), normal(m,s), truncnormal(m,s,a,b), lognormal(m,s), choice(a,...))")
    kind, inner = m.group(1), m.group(2)
    args = _split_args(inner) if inner.strip() else []
    if any(a == "" for a in args):
        raise ScenarioError(f"{where}: {text!r} has an empty argument")
    if kind == "choice":
        if not args:
            raise ScenarioError(f"{where}: {text!r} needs at least one value")
        return Distribution(kind, tuple(parse_value(a) for a in args), text)
    if kind not in _ARITY:
        raise ScenarioError(f"{where}: unknown distribution {kind!r} in {text!r} "
                            f"(one of {', '.join(list(_ARITY) + ['choice'])})")
    if len(args) != _ARITY[kind]:
        raise ScenarioError(f"{where}: {kind} takes {_ARITY[kind]} numbers, {text!r} has {len(args)}")
    try:
        nums = tuple(float(a) for a in args)
    except ValueError:
        raise ScenarioError(f"{where}: the parameters of {text!r} must be numbers") from None
    if not all(math.isfinite(x) for x in nums):
        raise ScenarioError(f"{where}: the parameters of {text!r} must be finite")
    if kind in ("normal", "truncnormal", "lognormal") and not nums[1] > 0:
        raise ScenarioError(f"{where}: the standard deviation of {text!r} must be positive")
    if kind == "lognormal" and not abs(nums[0]) + 10.0 * nums[1] < MAX_LOG_ARGUMENT:
        raise ScenarioError(f"{where}: lognormal(m,s) takes m and s of the log of the value: {text!r} gives values "
                            f"beyond exp({MAX_LOG_ARGUMENT:g}) (|m| + 10 s must be < {MAX_LOG_ARGUMENT:g})")
    bounds = {"uniform": nums[:2], "truncnormal": nums[2:]}.get(kind)
    if bounds and not bounds[1] > bounds[0]:
        raise ScenarioError(f"{where}: the bounds of {text!r} must satisfy a < b")
    return Distribution(kind, nums, text)


def parse_vary(text: str) -> Vary:
    """``"vehicles.0.speed_kmh=uniform(50,80)"`` -> :class:`Vary`."""
    key, sep, dist = str(text).partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"--vary {text!r} must be KEY=DIST, e.g. vehicles.0.speed_kmh=uniform(50,80)")
    key = dotted_key(Where(f"--vary {text!r}: KEY"), key)
    return Vary(key, parse_dist(dist, f"--vary {key}"))


def _probe_values(dist: Distribution) -> tuple:
    """Values of ``dist`` that show whether the scenario takes it: every choice,
    the ends of uniform and truncnormal, the median of normal and lognormal."""
    a = dist.args
    if dist.kind == "lognormal":
        return (math.exp(a[0]),)
    return {"choice": a, "uniform": a[:2], "truncnormal": a[2:], "normal": a[:1]}[dist.kind]


def _check_vary(sc: Scenario, vary: Vary) -> None:
    """Fail before the first run when the scenario rejects a value of ``--vary``
    (an unknown key, a choice that is no valid value, a bound out of range)."""
    for x in _probe_values(vary.dist):
        value = x if vary.dist.kind == "choice" else typed_value(vary.key, x)
        why = rejected_value(sc, vary.key, value)
        if why:
            raise ScenarioError(f"--vary {vary.key}={vary.dist.text}: the value {value!r} is rejected: {why}")


# ---------------------------------------------------------------- the draws
def _values_rng(seed: int, run: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(run), 0)))


def road_seed(seed: int, run: int) -> int:
    """The ISO 8608 road seed of run ``run`` (a uint32 from its child 1)."""
    return int(np.random.SeedSequence(int(seed), spawn_key=(int(run), 1)).generate_state(1)[0])


def draw_run(varies, seed: int, run: int) -> dict:
    """Run ``run``'s value of each varied key (drawn in the order given;
    integer keys such as ``road.seed`` rounded as in sweeps)."""
    rng = _values_rng(seed, run)
    out = {}
    for v in varies:
        x = v.dist.draw(rng)
        out[v.key] = x if v.dist.kind == "choice" else typed_value(v.key, x)
    return out


def run_overrides(sc: Scenario, varies, seed: int, run: int, keep_road: bool) -> dict:
    """Run ``run``'s overrides: :func:`draw_run`, plus its own ``road.seed``
    when its road is ISO 8608 and ``keep_road`` is False."""
    values = draw_run(varies, seed, run)
    if not keep_road and values.get("road.profile", sc.road.get("profile", "smooth")) == "iso8608":
        values["road.seed"] = road_seed(seed, run)
    return values


# ------------------------------------------------------------- statistics
def _bootstrap_ci(x: np.ndarray, statistic, rng) -> list | None:
    import scipy.stats as st

    if x.size < 3 or np.ptp(x) == 0:
        v = float(statistic(x, axis=-1)) if x.size else None
        return None if v is None else [v, v]
    res = st.bootstrap((x,), statistic, n_resamples=N_BOOTSTRAP, confidence_level=CONFIDENCE,
                       method="percentile", vectorized=True, rng=rng)
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def _p95(x, axis=-1):
    return np.percentile(x, 95, axis=axis)


def _bootstrap_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(BOOTSTRAP_STREAM,)))


#: Relative spread of per-run values below which they count as one value (no fit).
SPREAD_RTOL = 1e-12


def gumbel_characteristic(values) -> dict:
    """Gumbel (maxima) fit of per-crossing maxima and the value exceeded with
    probability :data:`CHARACTERISTIC_EXCEEDANCE` per crossing.

    Negative maxima (median < 0) are fitted on their magnitudes; ``value``
    carries the sign back.  Fewer than 3 distinct values, or a spread within
    :data:`SPREAD_RTOL` of the values (round-off, e.g. a linear response that
    scales with the drawn load): ``value`` None.  The fit runs on the
    standardised values (Gumbel is a location-scale family, so the fit is the
    same), which keeps it well scaled whatever the units.
    """
    import scipy.stats as st

    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    sign = -1.0 if x.size and np.median(x) < 0 else 1.0
    out = {"value": None, "loc": None, "scale": None,
           "method": "Gumbel maxima fit (scipy.stats.gumbel_r.fit, maximum likelihood) of the per-run values",
           "exceedance_probability": CHARACTERISTIC_EXCEEDANCE,
           "return_period_runs": 1.0 / CHARACTERISTIC_EXCEEDANCE}
    if len(np.unique(x)) < 3 or np.ptp(x) <= SPREAD_RTOL * np.max(np.abs(x)):
        return out
    centre, spread = float(np.mean(sign * x)), float(np.std(x))
    loc_z, scale_z = st.gumbel_r.fit((sign * x - centre) / spread)
    loc, scale = centre + spread * loc_z, spread * scale_z
    value = st.gumbel_r.ppf(1.0 - CHARACTERISTIC_EXCEEDANCE, loc, scale)
    out.update(value=float(sign * value), loc=float(sign * loc), scale=float(scale))
    return out


def describe(values, seed: int) -> dict:
    """The stats object of one quantity over the runs (module docstring);
    None entries (no DAF) and non-finite values are left out."""
    x = np.array([np.nan if v is None else float(v) for v in values], float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0, "mean": None, "std": None, "p05": None, "p50": None, "p95": None, "p99": None,
                "p95_ci": None, "characteristic": gumbel_characteristic(x)}
    p05, p50, p95, p99 = (float(q) for q in np.percentile(x, [5, 50, 95, 99]))
    return {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else None,
            "p05": p05, "p50": p50, "p95": p95, "p99": p99,
            "p95_ci": _bootstrap_ci(x, _p95, _bootstrap_rng(seed)),
            "characteristic": gumbel_characteristic(x)}


def convergence(values, seed: int, n_checkpoints: int = N_CHECKPOINTS) -> list[dict]:
    """Running mean and p95 of the first n runs with their percentile-bootstrap
    bands, at up to ``n_checkpoints`` log-spaced n (>= 5).  Each entry:
    ``runs, mean, mean_ci, std_error (std / sqrt(n)), p95, p95_ci``."""
    x = np.array([np.nan if v is None else float(v) for v in values], float)
    x = x[np.isfinite(x)]
    if x.size < 5:
        return []
    ns = np.unique(np.round(np.geomspace(5, x.size, n_checkpoints)).astype(int))
    out = []
    for n in ns:
        head = x[:n]
        out.append({"runs": int(n), "mean": float(head.mean()),
                    "mean_ci": _bootstrap_ci(head, np.mean, _bootstrap_rng(seed)),
                    "std_error": float(head.std(ddof=1) / math.sqrt(n)),
                    "p95": float(np.percentile(head, 95)), "p95_ci": _bootstrap_ci(head, _p95, _bootstrap_rng(seed))})
    return out


# ------------------------------------------------------- code allowances
@dataclass(frozen=True)
class CodeAllowance:
    """A code's dynamic allowance drawn on the DAF histogram."""

    label: str
    value: float
    clause: str


#: The allowances marked on the plot and stated in the summary.  EN 1991-2
#: has no dynamic factor of the determinant length for ROAD bridges: Load
#: Models 1 and 2 (section 4.3) include the dynamic amplification in their
#: characteristic values.  The determinant-length formulas of 6.4.5 (e.g.
#: Phi_2 = 1.44 / (sqrt(L_Phi) - 0.2) + 0.82) are for railway bridges and are
#: not used.  The explicit road-bridge factors are the fatigue ones.
CODE_ALLOWANCES = (
    CodeAllowance("Danish code, both vehicles (paper's introduction)", 1.25,
                  "the dynamic factor 1.25 the Aasvej paper checks against"),
    CodeAllowance("EN 1991-2 4.6.1(6): additional factor at an expansion joint", 1.30,
                  "Delta phi_fat = 1.30 (1 - D / 26 m) >= 1 (Figure 4.7), D = 0 m: at the joint"),
    CodeAllowance("EN 1991-2 Annex B: phi_fat, good roughness", 1.20,
                  "damage-equivalent dynamic factor of recorded traffic, pavement of good roughness"),
    CodeAllowance("EN 1991-2 Annex B: phi_fat, medium roughness", 1.40,
                  "damage-equivalent dynamic factor of recorded traffic, pavement of medium roughness"),
)
EN1991_2_NOTE = ("EN 1991-2 (road bridges): Load Models 1 and 2 include the dynamic amplification (section 4.3), "
                 "so there is no separate factor of the determinant length; the marked EN values are the fatigue "
                 "factors Delta phi_fat (4.6.1(6)) and phi_fat (Annex B). The rail formula "
                 "Phi_2 = 1.44/(sqrt(L_Phi)-0.2)+0.82 (6.4.5.2) is not used.")


# ----------------------------------------------------------- the study
@dataclass
class StatsResult:
    """Outcome of :func:`monte_carlo`.  ``rows``: one dict per run (``run``,
    the varied values, ``road.seed`` if drawn, ``daf_max``,
    ``<effect>.daf``, ``<effect>.dynamic_extreme``)."""

    scenario: str
    runs: int
    seed: int
    vary: list
    rows: list
    daf_max: dict
    effects: list
    convergence: list
    stopped_by: str
    wall_time_s: float
    csv: str | None = None
    code_allowances: list = field(default_factory=lambda: [vars(a) for a in CODE_ALLOWANCES])
    note: str = EN1991_2_NOTE

    def to_dict(self) -> dict:
        """The ``vbi stats --json`` object (keys in the docs, Outputs); rows stay in the CSV."""
        return {k: v for k, v in vars(self).items() if k != "rows"}


def _row(run: int, values: dict, result) -> dict:
    row = {"run": run, **values, "daf_max": result.daf_max}
    for e in result.effects:
        row[f"{e['name']}.daf"] = e["daf"]
        row[f"{e['name']}.dynamic_extreme"] = e["dynamic_extreme"]
    return row


def _cell(text: str):
    if text == "":
        return None
    try:
        return int(text) if re.fullmatch(r"-?\d+", text) else float(text)
    except ValueError:
        return text


def read_runs_csv(path) -> list[dict]:
    """Rows of a runs CSV (empty cells -> None, numbers -> int / float)."""
    with open(path, newline="") as fh:
        return [{k: _cell(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def write_runs_csv(rows, path) -> pathlib.Path:
    """All rows, atomically (:func:`vbi_env.io.atomic_write_text`); floats as ``repr`` (exact)."""
    keys = list(rows[0]) if rows else []
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else repr(r[k]) if isinstance(r[k], float) else r[k] for k in keys})
    return atomic_write_text(path, buf.getvalue())


def _canonical(value):
    """``value`` with every int (not bool) as float: ``--set speed_kmh=60`` and
    ``60.0`` give the same scenario, so they must give the same study hash."""
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _study_meta(sc: Scenario, seed: int, varies, fixed_road: bool) -> dict:
    # the absolute base folder: the same scenario given by a relative or an absolute path is one study
    raw = json.dumps([_canonical(sc.raw), str(pathlib.Path(sc.base_dir).resolve())], sort_keys=True, default=str)
    return {"scenario": sc.name, "scenario_sha256": hashlib.sha256(raw.encode()).hexdigest(), "seed": int(seed),
            "vary": [f"{v.key}={v.dist.text}" for v in varies], "fixed_road": bool(fixed_road)}


def _resume(out_dir: pathlib.Path, meta: dict) -> list[dict]:
    """Rows already in ``out_dir`` (after checking they are this study's)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    meta_path, csv_path = out_dir / META_JSON, out_dir / RUNS_CSV
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ScenarioError(f"--out {out_dir}: {META_JSON} is damaged (not JSON: {exc}); "
                                "use another folder or restore the file") from None
        if not isinstance(old, dict):
            raise ScenarioError(f"--out {out_dir}: {META_JSON} = {old!r}: expected a JSON object")
        diff = [k for k in meta if old.get(k) != meta[k]]
        if diff:
            raise ScenarioError(f"--out {out_dir} holds another study ({', '.join(diff)} differ: "
                                f"{', '.join(f'{old.get(k)!r} vs {meta[k]!r}' for k in diff)}); use another folder")
    else:
        atomic_write_text(meta_path, json.dumps(meta, indent=1))
    return read_runs_csv(csv_path) if csv_path.exists() else []


def _summaries(rows, seed: int) -> tuple:
    names = [k[:-4] for k in rows[0] if k.endswith(".daf")] if rows else []
    effects = [{"name": n, "daf": describe([r[f"{n}.daf"] for r in rows], seed),
                "dynamic_extreme": describe([r[f"{n}.dynamic_extreme"] for r in rows], seed)} for n in names]
    return describe([r["daf_max"] for r in rows], seed), effects


def monte_carlo(scenario, runs: int, seed: int = 0, vary=(), budget_s: float | None = None, out_dir=None,
                fixed_road: bool = False, chunk: int = 16, progress: bool = True,
                overrides: dict | None = None, backend: str = "cpu") -> StatsResult:
    """Run a Monte Carlo study of one crossing.

    Parameters
    ----------
    scenario : :class:`Scenario` or path
    runs : number of runs N (>= 1)
    seed : root of the seed tree (int >= 0)
    vary : :class:`Vary` items or ``"KEY=DIST"`` strings
    budget_s : stop after the chunk during which this wall time (s) is reached
    out_dir : folder of ``runs.csv`` (rewritten atomically after each chunk)
        and ``stats_meta.json``; an existing study there is resumed (its runs
        are kept, the next run is ``len(rows)``) if it has the same scenario,
        seed, vary list and fixed_road
    fixed_road : keep the scenario's ``road.seed`` for every run
    chunk : runs per :func:`simulate_batch` call
    overrides : dotted-key overrides applied to the scenario first (``--set``)
    backend : ``"cpu"`` or ``"cuda"`` (:func:`simulate_batch`; on a GPU raise
        ``chunk`` to thousands of runs)
    """
    from .simulation import simulate_batch
    from .solver.fixed_step import check_backend

    check_backend(backend, available=True)

    runs = integer(Where("runs"), runs, ge=1)
    seed = integer(Where("seed"), seed, ge=0)
    chunk = integer(Where("chunk"), chunk, ge=1)
    if budget_s is not None:
        number(Where("budget_s"), budget_s, gt=0.0)
    varies = [v if isinstance(v, Vary) else parse_vary(v) for v in vary]
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"--vary names a key twice: {keys}")
    if fixed_road and "road.seed" in keys:
        raise ScenarioError("--fixed-road and --vary road.seed=... contradict each other")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides)
    if isinstance(scenario, Scenario) and overrides:
        sc = with_overrides(sc, overrides)
    keep_road = fixed_road or "road.seed" in keys
    for v in varies:
        _check_vary(sc, v)
    out_dir = pathlib.Path(out_dir) if out_dir is not None else None
    rows = _resume(out_dir, _study_meta(sc, seed, varies, fixed_road)) if out_dir else []
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=runs, initial=min(len(rows), runs), desc="stats", unit="run", file=sys.stderr)
    bridges: dict = {}
    stopped_by = "runs"
    while len(rows) < runs:
        if budget_s is not None and time.perf_counter() - start >= budget_s:
            stopped_by = "budget"
            break
        ks = range(len(rows), min(runs, len(rows) + chunk))
        values = [run_overrides(sc, varies, seed, k, keep_road) for k in ks]
        results = simulate_batch([with_overrides(sc, v) for v in values], bridges=bridges, backend=backend)
        rows += [_row(k, v, r) for k, v, r in zip(ks, values, results)]
        if out_dir:
            write_runs_csv(rows, out_dir / RUNS_CSV)
        if bar is not None:
            bar.update(len(ks))
    if bar is not None:
        bar.close()
    rows = rows[:runs]
    daf_max, effects = _summaries(rows, seed)
    return StatsResult(sc.name, len(rows), seed, [f"{v.key}={v.dist.text}" for v in varies], rows, daf_max, effects,
                       convergence([r["daf_max"] for r in rows], seed), stopped_by, time.perf_counter() - start,
                       str(out_dir / RUNS_CSV) if out_dir else None)


# ------------------------------------------------------------------ plot
def plot_stats(result: StatsResult, path) -> pathlib.Path:
    """Histogram of ``daf_max`` with the code allowances, p95 and the
    characteristic value marked; beside it the convergence of the running
    mean and p95 with their bootstrap bands vs the number of runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    x = np.array([r["daf_max"] for r in result.rows if r["daf_max"] is not None], float)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13.0, 5.8))
    ax.hist(x, bins=max(10, min(60, int(np.sqrt(x.size)) * 2)), color="0.7", edgecolor="0.4")
    styles = ("-", "--", ":", "-.")
    for a, ls in zip(CODE_ALLOWANCES, styles):
        ax.axvline(a.value, color="tab:red", ls=ls, lw=1.3, label=f"{a.value:.2f}  {a.label}")
    s = result.daf_max
    if s["p95"] is not None:
        ax.axvline(s["p95"], color="tab:blue", lw=1.3, label=f"p95 = {s['p95']:.3f}")
    char = s["characteristic"]["value"]
    if char is not None:
        ax.axvline(char, color="tab:green", lw=1.3,
                   label=f"Gumbel, 5 % per crossing = {char:.3f}")
    ax.set_xlabel("DAF max over effects")
    ax.set_ylabel("runs")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    ax.set_title(f"{result.runs} runs, seed {result.seed}", fontsize=10)
    conv = result.convergence
    if conv:
        n = np.array([c["runs"] for c in conv])
        for key, color in (("mean", "tab:blue"), ("p95", "tab:orange")):
            y = np.array([c[key] for c in conv])
            band = np.array([c[f"{key}_ci"] for c in conv], float)
            bx.plot(n, y, color=color, marker="o", ms=3, label=f"running {key}")
            bx.fill_between(n, band[:, 0], band[:, 1], color=color, alpha=0.25,
                            label=f"{key}: 95 % bootstrap band")
        bx.set_xscale("log")
        bx.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        bx.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        bx.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    bx.set_xlabel("runs")
    bx.set_ylabel("DAF max")
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    bx.set_title("convergence", fontsize=10)
    fig.suptitle(f"{result.scenario}: Monte Carlo DAF")
    fig.text(0.01, 0.005, EN1991_2_NOTE, fontsize=6.5, ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
