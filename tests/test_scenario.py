"""Scenario loading and strict validation (interface.md)."""
import pytest

import vbi_env
from vbi_env.errors import ScenarioError
from vbi_env.scenario import get_key

from .conftest import SCENARIOS

BASE = SCENARIOS / "asvej_beam_scania.toml"


def write(tmp_path, text):
    if not (tmp_path / "bridges").exists():
        (tmp_path / "bridges").symlink_to(SCENARIOS / "bridges")
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_all_shipped_scenarios_load():
    for path in sorted(SCENARIOS.glob("*.toml")):
        sc = vbi_env.load_scenario(path)
        assert sc.vehicles and sc.dt_s > 0


def test_unknown_key_names_key_and_line(tmp_path):
    text = BASE.read_text().replace("dt = 0.001", "dt = 0.001\nfoo = 3")
    with pytest.raises(ScenarioError, match=r"s\.toml:13: solver\.foo: unknown key"):
        vbi_env.load_scenario(write(tmp_path, text))


def test_bad_values(tmp_path):
    text = BASE.read_text()
    with pytest.raises(ScenarioError, match="speed_kmh = -5"):
        vbi_env.load_scenario(write(tmp_path, text.replace("speed_kmh = 60.0", "speed_kmh = -5.0")))
    with pytest.raises(ScenarioError, match="direction"):
        vbi_env.load_scenario(write(tmp_path, text.replace("direction = 1", "direction = 2")))
    with pytest.raises(ScenarioError, match="not found"):
        vbi_env.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="bridge.file"):
        vbi_env.load_scenario(write(tmp_path, text.replace("bridges/asvej_beam.toml", "nope.toml")))


def test_set_overrides():
    sc = vbi_env.load_scenario(BASE, {"vehicles.0.speed_kmh": 80.0, "solver.dt": 0.0005})
    assert sc.vehicles[0].speed_mps == pytest.approx(80 / 3.6)
    assert sc.dt_s == 0.0005
    assert get_key(sc.raw, "vehicles.0.speed_kmh") == 80.0


def test_wheels_off_deck_and_dt_too_large_rejected_at_run():
    sc = vbi_env.load_scenario(BASE, {"vehicles.0.lateral_position": 0.5})
    with pytest.raises(ScenarioError, match="off the deck"):
        vbi_env.simulate(sc)
    sc = vbi_env.load_scenario(BASE, {"solver.dt": 0.04})
    with pytest.raises(ScenarioError, match="too large"):
        vbi_env.simulate(sc)


def test_dump_replays_identically(tmp_path):
    sc = vbi_env.load_scenario(BASE, {"vehicles.0.speed_kmh": 75.0})
    path = vbi_env.dump_scenario(sc, tmp_path / "copy.toml")
    again = vbi_env.load_scenario(path)
    a = vbi_env.simulate(sc, record_history=False)
    b = vbi_env.simulate(again, record_history=False)
    assert a.daf_max == b.daf_max
