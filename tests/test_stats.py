"""Monte Carlo statistics (vbi_env.stats, vbi stats; issue 12, item 1)."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.special

from vbi_env.errors import ScenarioError
from vbi_env.scenario import scenario_from_dict, with_overrides
from vbi_env.stats import (describe, gumbel_characteristic, monte_carlo, parse_dist, parse_vary, plot_stats,
                           read_runs_csv)

CHEAP = {"name": "cheap-beam-sprung-mass", "free_vibration": 0.2,
         "bridge": {"model": "beam", "spans": [20.0], "EI": 1.0e10, "mass_per_length": 10000.0, "width": 10.0,
                    "damping_ratio": 0.02, "n_modes": 2, "quasi_static_correction": True},
         "road": {"profile": "iso8608", "class": "C", "seed": 3, "approach_length": 2.0},
         "solver": {"dt": 0.002},
         "vehicles": [{"type": "sprung-mass", "mass": 20000.0, "stiffness": 4.0e6, "damping": 2.0e4,
                       "speed_kmh": 60.0}]}
VARY = ["vehicles.0.speed_kmh=uniform(40,90)", "vehicles.0.mass=truncnormal(20000,3000,15000,24000)"]


@pytest.fixture(scope="module")
def cheap():
    return scenario_from_dict(CHEAP)


def numbers(res):
    """Everything numeric a study reports, for exact comparison."""
    d = res.to_dict()
    return json.dumps([res.rows, d["daf_max"], d["effects"], d["convergence"]], sort_keys=True)


# ------------------------------------------------------------ distributions
@pytest.mark.parametrize("text", ["uniform(1)", "uniform(2,1)", "normal(0,-1)", "normal(0,1,2)", "gauss(0,1)",
                                  "truncnormal(0,1,2,1)", "lognormal(0,nan)", "uniform(a,b)", "choice()",
                                  "normal(0,1", "normal(0,,1)"])
def test_bad_dist_text(text):
    with pytest.raises(ScenarioError, match=r"--vary"):
        parse_dist(text)


def test_bad_dist_exit_2(tmp_path):
    path = tmp_path / "c.toml"
    import tomli_w

    path.write_text(tomli_w.dumps(CHEAP))
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "stats", str(path), "--runs", "3",
                        "--vary", "vehicles.0.speed_kmh=uniform(90,40)"], capture_output=True, text=True)
    assert p.returncode == 2 and "uniform(90,40)" in p.stderr and "Traceback" not in p.stderr


def _sample(text, n=8000, seed=5):
    dist = parse_dist(text)
    rng = np.random.default_rng(seed)
    return np.array([dist.draw(rng) for _ in range(n)])


def _within_3_se(x, mean, std):
    """Sample mean within 3 standard errors, sample std within 3 of its standard errors (~ s / sqrt(2n))."""
    n = x.size
    assert abs(x.mean() - mean) < 3 * std / math.sqrt(n)
    assert abs(x.std(ddof=1) - std) < 3 * std / math.sqrt(2 * n) * 1.5     # 1.5: non-normal kurtosis


def test_distribution_moments():
    _within_3_se(_sample("normal(3.0, 0.5)"), 3.0, 0.5)
    x = _sample("uniform(2, 5)")
    assert x.min() >= 2 and x.max() <= 5
    _within_3_se(x, 3.5, 3 / math.sqrt(12))
    m, s = 0.1, 0.25
    _within_3_se(_sample(f"lognormal({m},{s})"), math.exp(m + s * s / 2),
                 math.sqrt((math.exp(s * s) - 1) * math.exp(2 * m + s * s)))
    # truncated normal: bounds respected; mean and variance of the truncated normal (closed form)
    m, s, a, b = 20000.0, 3000.0, 15000.0, 24000.0
    x = _sample(f"truncnormal({m},{s},{a},{b})")
    assert x.min() >= a and x.max() <= b
    al, be = (a - m) / s, (b - m) / s
    pdf = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi)        # noqa: E731
    Z = 0.5 * (scipy.special.erf(be / math.sqrt(2)) - scipy.special.erf(al / math.sqrt(2)))
    mean = m + s * (pdf(al) - pdf(be)) / Z
    var = s * s * (1 + (al * pdf(al) - be * pdf(be)) / Z - ((pdf(al) - pdf(be)) / Z) ** 2)
    _within_3_se(x, mean, math.sqrt(var))
    c = _sample('choice(A, "B", 3)', n=3000).astype(str)
    counts = {v: int((c == v).sum()) for v in ("A", "B", "3")}
    assert sum(counts.values()) == 3000 and all(abs(k - 1000) < 3 * math.sqrt(3000 * 2 / 9) for k in counts.values())


def test_gumbel_characteristic_any_scale_and_round_off_spread():
    """The fit does not depend on the units: a Gumbel sample of scale 1e-3 about
    1e6 gives the closed-form value (the unscaled ML fit overflows there), and
    values equal up to round-off (a linear response scaled by a drawn load) get
    no fit rather than an error."""
    mu, beta = 1.0e6, 1.0e-3
    z = np.random.default_rng(3).gumbel(0.0, 1.0, 5000)
    want_z = -math.log(-math.log(0.95))
    got = gumbel_characteristic(mu + beta * z)
    assert (got["value"] - mu) / beta == pytest.approx(want_z, rel=5e-2)
    assert got["scale"] == pytest.approx(beta, rel=5e-2)
    flat = 1.0137 * (1.0 + 2.2e-16 * np.random.default_rng(4).integers(-2, 3, 12))
    assert gumbel_characteristic(flat)["value"] is None


def test_gumbel_characteristic_closed_form():
    """On a large Gumbel sample the fitted 5 % value is the closed form
    x = mu - beta ln(-ln 0.95); negative maxima keep their sign."""
    mu, beta = 1.2, 0.05
    x = np.random.default_rng(2).gumbel(mu, beta, 20000)
    want = mu - beta * math.log(-math.log(0.95))
    got = gumbel_characteristic(x)
    assert got["value"] == pytest.approx(want, rel=2e-3) and got["exceedance_probability"] == 0.05
    assert gumbel_characteristic(-x)["value"] == pytest.approx(-want, rel=2e-3)
    s = describe(list(x[:400]) + [None], seed=0)
    assert s["n"] == 400 and s["p95_ci"][0] < np.percentile(x, 95) < s["p95_ci"][1]


# ------------------------------------------------------------------ studies
def test_same_seed_bit_identical_and_chunk_resume(cheap, tmp_path):
    whole = monte_carlo(cheap, 9, seed=4, vary=VARY, chunk=16, progress=False)
    again = monte_carlo(cheap, 9, seed=4, vary=VARY, chunk=16, progress=False)
    assert numbers(whole) == numbers(again)
    # interrupted after 5 runs (chunks of 2), resumed with chunks of 3
    part = monte_carlo(cheap, 5, seed=4, vary=VARY, chunk=2, progress=False, out_dir=tmp_path / "mc")
    assert part.runs == 5 and len(read_runs_csv(tmp_path / "mc" / "runs.csv")) == 5
    resumed = monte_carlo(cheap, 9, seed=4, vary=VARY, chunk=3, progress=False, out_dir=tmp_path / "mc")
    assert numbers(resumed) == numbers(whole)
    assert read_runs_csv(tmp_path / "mc" / "runs.csv") == whole.rows
    # every run drew its own road; speeds and masses in their ranges
    seeds = [r["road.seed"] for r in whole.rows]
    assert len(set(seeds)) == 9
    assert all(40 <= r["vehicles.0.speed_kmh"] <= 90 and 15000 <= r["vehicles.0.mass"] <= 24000 for r in whole.rows)
    with pytest.raises(ScenarioError, match="another study"):
        monte_carlo(cheap, 9, seed=5, vary=VARY, progress=False, out_dir=tmp_path / "mc")


def test_fixed_road_and_budget(cheap):
    fixed = monte_carlo(cheap, 3, seed=1, fixed_road=True, progress=False)
    assert "road.seed" not in fixed.rows[0]
    assert len({r["daf_max"] for r in fixed.rows}) == 1          # nothing varies: the same crossing
    with pytest.raises(ScenarioError, match="contradict"):
        monte_carlo(cheap, 3, vary=["road.seed=choice(1,2)"], fixed_road=True, progress=False)
    short = monte_carlo(cheap, 10_000, seed=1, chunk=2, budget_s=0.5, progress=False)
    assert short.stopped_by == "budget" and 2 <= short.runs < 10_000


def test_another_seed_p95_inside_interval(cheap, tmp_path):
    """A smooth road (no road synthesis: cheap), the speed drawn."""
    smooth = with_overrides(cheap, {"road": {"profile": "smooth", "approach_length": 2.0}})
    a = monte_carlo(smooth, 160, seed=10, vary=VARY[:1], chunk=80, progress=False)
    b = monte_carlo(smooth, 160, seed=11, vary=VARY[:1], chunk=80, progress=False)
    lo, hi = a.daf_max["p95_ci"]
    assert lo < a.daf_max["p95"] < hi
    assert lo <= b.daf_max["p95"] <= hi
    assert numbers(a) != numbers(b)
    png = plot_stats(a, tmp_path / "mc.png")
    assert png.stat().st_size > 20_000
    conv = a.convergence
    assert conv[-1]["runs"] == 160 and conv[-1]["mean"] == pytest.approx(a.daf_max["mean"], rel=1e-12)


def test_cli_json_keys(tmp_path):
    import tomli_w

    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(CHEAP))
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "stats", str(path), "--runs", "6", "--seed", "3",
                        "--vary", VARY[0], "--json", "--no-progress", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, check=True)
    out = json.loads(p.stdout)
    assert out["runs"] == 6 and out["seed"] == 3
    keys = {"mean", "std", "p05", "p50", "p95", "p99", "p95_ci", "characteristic"}
    assert keys <= set(out["daf_max"])
    assert {e["name"] for e in out["effects"]} == {"span1_mid_deflection", "span1_mid_moment"}
    for e in out["effects"]:
        assert keys <= set(e["daf"]) and keys <= set(e["dynamic_extreme"])
    assert {"method", "exceedance_probability", "value"} <= set(out["daf_max"]["characteristic"])
    assert [a["value"] for a in out["code_allowances"]][:2] == [1.25, 1.30]
    assert len(read_runs_csv(tmp_path / "o" / "runs.csv")) == 6


def test_parse_vary():
    v = parse_vary("vehicles.0.params.modules.1.mass = truncnormal(39400, 4000, 30000, 46000)")
    assert v.key == "vehicles.0.params.modules.1.mass" and v.dist.kind == "truncnormal"
    with pytest.raises(ScenarioError, match="KEY=DIST"):
        parse_vary("uniform(1,2)")


def test_vary_simple_vehicle_params_linear_response():
    """A moving force on a linear bridge: every dynamic extreme is
    proportional to the drawn force (vehicles.0.params.force)."""
    raw = {**CHEAP, "road": {"profile": "smooth", "approach_length": 2.0},
           "vehicles": [{"type": "force", "force": 1.0e5, "speed_kmh": 70.0}]}
    res = monte_carlo(scenario_from_dict(raw), 6, seed=2, vary=["vehicles.0.params.force=lognormal(11.5,0.3)"],
                      progress=False)
    forces = np.array([r["vehicles.0.params.force"] for r in res.rows])
    assert np.ptp(forces) > 0.1 * forces.mean()
    for name in ("span1_mid_deflection", "span1_mid_moment"):
        ratio = np.array([r[f"{name}.dynamic_extreme"] for r in res.rows]) / forces
        assert np.ptp(ratio) <= 1e-9 * np.abs(ratio).max()
        dafs = np.array([r[f"{name}.daf"] for r in res.rows])
        assert np.ptp(dafs) <= 1e-12 * dafs.max()           # the DAF does not depend on the force



CHEAP_TOML = """name = "cheap-beam-sprung-mass"
free_vibration = 0.2
[bridge]
model = "beam"
spans = [20.0]
EI = 1.0e10
mass_per_length = 10000.0
width = 10.0
damping_ratio = 0.02
n_modes = 2
quasi_static_correction = true
[road]
profile = "iso8608"
class = "C"
seed = 3
approach_length = 2.0
[solver]
dt = 0.002
[[vehicles]]
type = "sprung-mass"
mass = 20000.0
stiffness = 4.0e6
damping = 2.0e4
speed_kmh = 60.0
"""


def test_resume_ignores_path_spelling_and_int_vs_float(tmp_path, monkeypatch):
    """The same scenario by a relative or an absolute path, with a key set to
    60 or 60.0, is one study: the second call resumes instead of refusing;
    another value is still another study."""
    from vbi_env.scenario import load_scenario

    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "cheap.toml").write_text(CHEAP_TOML)
    monkeypatch.chdir(tmp_path)
    first = monte_carlo(load_scenario("sc/cheap.toml", {"vehicles.0.speed_kmh": 60}), 3, seed=2, progress=False,
                        out_dir="mc")
    again = monte_carlo(load_scenario(str(tmp_path / "sc" / "cheap.toml"), {"vehicles.0.speed_kmh": 60.0}), 5,
                        seed=2, progress=False, out_dir=tmp_path / "mc")
    assert again.rows[:3] == first.rows and again.runs == 5
    with pytest.raises(ScenarioError, match="another study"):
        monte_carlo(load_scenario("sc/cheap.toml", {"vehicles.0.speed_kmh": 61}), 6, seed=2, progress=False,
                    out_dir="mc")
