"""Parameter sweeps (vbi_env.sweep, vbi sweep)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from vbi_env.scenario import load_scenario, with_overrides
from vbi_env.simulation import simulate
from vbi_env.sweep import axle_spacings, parse_param, plot_sweep, run_sweep

from .conftest import SCENARIOS

FAST = {"road.approach_length": 5.0, "free_vibration": 0.3}
KEY = "vehicles.0.speed_kmh"


@pytest.fixture(scope="module")
def base():
    return load_scenario(SCENARIOS / "asvej_beam_scania.toml", FAST)


def test_parse_param():
    assert parse_param("vehicles.0.speed_kmh=10:90:41") == (KEY, 10.0, 90.0, 41)
    from vbi_env.errors import ScenarioError

    with pytest.raises(ScenarioError):
        parse_param("vehicles.0.speed_kmh=10:90")


def test_1d_sweep_equals_single_runs(base, tmp_path):
    out = run_sweep(base, [(KEY, 60.0, 90.0, 4)], progress=False, chunk=3, csv_path=tmp_path / "s.csv")
    rows = out["rows"]
    assert [r[KEY] for r in rows] == [60.0, 70.0, 80.0, 90.0]
    for r in rows[::3]:
        single = simulate(with_overrides(base, {KEY: r[KEY]}), record_history=False)
        assert abs(r["daf_max"] - single.daf_max) <= 1e-9
        for e in single.effects:
            if e["daf"] is not None:
                assert abs(r[f"{e['name']}.daf"] - e["daf"]) <= 1e-9
    assert (tmp_path / "s.csv").read_text().count("\n") == 5
    png = plot_sweep(rows, out["params"], tmp_path / "s.png", resonance=out["resonance"])
    assert png.stat().st_size > 10_000
    f1 = out["frequencies_hz"][0]
    assert {round(r["spacing_m"], 3) for r in out["resonance"]} == set(axle_spacings(
        single.system.vehicles[0]).tolist())
    assert all(abs(r["speed"] - 3.6 * f1 * r["spacing_m"]) < 1e-9 for r in out["resonance"])


def test_2d_sweep_heat_map(base, tmp_path):
    params = [(KEY, 70.0, 90.0, 2), ("vehicles.0.lateral_position", 3.0, 6.0, 2)]
    out = run_sweep(base, params, progress=False)
    assert len(out["rows"]) == 4 and all(np.isfinite(r["daf_max"]) for r in out["rows"])
    png = plot_sweep(out["rows"], params, tmp_path / "heat.png")
    assert png.stat().st_size > 10_000


def test_cli_sweep_json(tmp_path):
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "sweep", str(SCENARIOS / "asvej_beam_scania.toml"),
                        "--param", f"{KEY}=80:90:2", "--set", "road.approach_length=5", "--set", "free_vibration=0.3",
                        "--plot", str(tmp_path / "p.png"), "--csv", str(tmp_path / "p.csv"), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert len(out["rows"]) == 2 and out["rows"][1][KEY] == 90.0
    assert (tmp_path / "p.png").exists() and (tmp_path / "p.csv").exists()
    bad = subprocess.run([sys.executable, "-m", "vbi_env.cli", "sweep", str(SCENARIOS / "asvej_beam_scania.toml"),
                          "--param", f"{KEY}=80:90", "--json"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_tied_keys_set_every_key(tmp_path):
    """A comma-separated --param key sets all its keys to the grid value: a
    tied speed sweep of two Scanias equals single runs with both speeds set."""
    sc = load_scenario(SCENARIOS / "asvej_beam_scania_scania_same.toml", FAST)
    tied = "vehicles.0.speed_kmh,vehicles.1.speed_kmh"
    assert parse_param(tied + "=50:80:2")[0] == tied
    out = run_sweep(sc, [(tied, 50.0, 80.0, 2)], progress=False)
    for r in out["rows"]:
        single = simulate(with_overrides(sc, {"vehicles.0.speed_kmh": r[tied], "vehicles.1.speed_kmh": r[tied]}),
                          record_history=False)
        assert abs(r["daf_max"] - single.daf_max) <= 1e-9
    lead_only = simulate(with_overrides(sc, {"vehicles.0.speed_kmh": 80.0}), record_history=False)
    assert abs(out["rows"][1]["daf_max"] - lead_only.daf_max) > 1e-6
    assert {r["key"] for r in out["resonance"]} == {tied}
    from vbi_env.errors import ScenarioError

    with pytest.raises(ScenarioError):
        parse_param("vehicles.0.speed_kmh,=50:80:2")
