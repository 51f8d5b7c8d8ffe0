"""Vehicle data overrides: ``vehicles.N.params.<path>`` (issue 12, item 6)."""
import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg

from vbi_env.errors import ScenarioError
from vbi_env.scenario import get_key, load_scenario, with_overrides
from vbi_env.simulation import vehicle_models
from vbi_env.vehicles import describe_vehicle, load_vehicle

from .conftest import SCENARIOS

G = 9.81


def scania_axle_loads_kg(trailer_mass_kg: float) -> dict:
    """Hand statics of the Scania (data file values): the trailer body rests on
    the kingpin (5.61 m ahead of its CG) and on its tridem group (equal axle
    loads, resultant at the group centroid -3.20 m); the kingpin load sits on
    the tractor 1.80 m behind its CG, which rests on the front axle (+1.25 m)
    and the rear tandem group (centroid -1.775 m).  Axle masses go straight to
    the ground."""
    kingpin = trailer_mass_kg * 3.20 / (5.61 + 3.20)
    trailer_axle = (trailer_mass_kg - kingpin) / 3 + 700.0
    # tractor body 4500 kg: F + R = 4500 + K, 1.25 F - 1.775 R = -1.80 K
    R = (1.25 * (4500.0 + kingpin) + 1.80 * kingpin) / (1.25 + 1.775)
    F = 4500.0 + kingpin - R
    return {"tractor/axle1": F + 700.0, "tractor/axle2": R / 2 + 1300.0, "tractor/axle3": R / 2 + 1300.0,
            "trailer/axle1": trailer_axle, "trailer/axle2": trailer_axle, "trailer/axle3": trailer_axle}


@pytest.mark.parametrize("trailer_mass", [39400.0, 30000.0, 25000.0])
def test_payload_override_static_axle_loads(trailer_mass):
    model = load_vehicle("scania-48t", {"modules.1.mass": trailer_mass})
    got = describe_vehicle(model)["axle_loads_kg"]
    want = scania_axle_loads_kg(trailer_mass)
    for name, load in want.items():
        assert got[name] == pytest.approx(load, rel=1e-9), name
    assert model.static_load_N.sum() == pytest.approx(G * (trailer_mass + 4500.0 + 700 + 2 * 1300 + 3 * 700), rel=1e-12)


def test_scenario_params_table_and_set_reach_the_model():
    sc = load_scenario(SCENARIOS / "asvej_beam_scania.toml",
                       {"vehicles.0.params.modules.1.mass": 30000.0, "vehicles.0.params.tyres.rear.k_t": 1.5e6})
    assert sc.raw["vehicles"][0]["params"] == {"modules.1.mass": 30000.0, "tyres.rear.k_t": 1.5e6}
    (m,) = vehicle_models(sc)
    assert m.total_mass_kg == pytest.approx(30000.0 + 4500.0 + 700 + 2 * 1300 + 3 * 700)
    assert set(np.unique(m.tyre_k_N_per_m)) == {1.0e6, 1.5e6}
    # a nested params table means the same as dotted keys
    raw = sc.raw
    nested = with_overrides(sc, {"vehicles.0.params": {"modules.1.mass": 30000.0, "tyres": {"rear": {"k_t": 1.5e6}}}})
    assert nested.vehicles[0].params == sc.vehicles[0].params
    assert get_key(raw, "vehicles.0.params.tyres.rear.k_t") == 1.5e6
    assert get_key(raw, "vehicles.0.params.suspensions.leaf.k_s") == 1800e3        # from the data file


def _one_body_toml(k_front: float, k_rear: float) -> str:
    return f"""
name = "box"
max_speed_kmh = 80.0
[suspensions.s]
k_s = 5.0e5
c_s = 0.0
F_pull = 0.0
F_comp = 0.0
[tyres.f]
k_t = {k_front}
c_t = 0.0
[tyres.r]
k_t = {k_rear}
c_t = 0.0
[[modules]]
name = "body"
mass = 8000.0
pitch_inertia = 30000.0
roll_inertia = 5000.0
  [[modules.axles]]
  kind = "solid"
  xi = 2.0
  mass = 500.0
  roll_inertia = 300.0
  spring_track = 1.2
  tyre_track = 2.0
  suspension = "s"
  tyre = "f"
  [[modules.axles]]
  kind = "solid"
  xi = -3.0
  mass = 800.0
  roll_inertia = 400.0
  spring_track = 1.0
  tyre_track = 1.8
  suspension = "s"
  tyre = "r"
"""


def hand_frequencies_hz(k_front: float, k_rear: float) -> np.ndarray:
    """Independent 7-DOF eigen solve of the box vehicle above: q = (z, theta,
    phi, z1, phi1, z2, phi2); each spring at (xi, +-w1/2) joins the body point
    z + xi theta + eta phi to the axle point z_a + eta phi_a; each tyre at
    +-w2/2 joins the axle point to the rigid ground."""
    M = np.diag([8000.0, 30000.0, 5000.0, 500.0, 300.0, 800.0, 400.0])
    K = np.zeros((7, 7))
    for xi, w1, w2, kt, a in ((2.0, 1.2, 2.0, k_front, 3), (-3.0, 1.0, 1.8, k_rear, 5)):
        for side in (1.0, -1.0):
            r = np.zeros(7)
            r[[0, 1, 2]] = 1.0, xi, side * w1 / 2
            r[[a, a + 1]] = -1.0, -side * w1 / 2
            K += 5.0e5 * np.outer(r, r)
            t = np.zeros(7)
            t[[a, a + 1]] = 1.0, side * w2 / 2
            K += kt * np.outer(t, t)
    return np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)


def test_tyre_stiffness_override_frequencies(tmp_path):
    path = tmp_path / "box.toml"
    path.write_text(_one_body_toml(1.0e6, 2.0e6))
    base = describe_vehicle(load_vehicle(str(path)))["frequencies_hz"]
    np.testing.assert_allclose(base, hand_frequencies_hz(1.0e6, 2.0e6), rtol=1e-9)
    stiff = describe_vehicle(load_vehicle(str(path), {"tyres.f.k_t": 2.5e6}))["frequencies_hz"]
    want = hand_frequencies_hz(2.5e6, 2.0e6)
    np.testing.assert_allclose(stiff, want, rtol=1e-9)
    # the front axle hop (the mode at sqrt((2 k_t + 2 k_s) / m_1) in the rigid-body limit) moves up
    hop = lambda k: np.sqrt((2 * k + 2 * 5.0e5) / 500.0) / (2 * np.pi)     # noqa: E731
    assert min(abs(np.array(stiff) - hop(2.5e6))) / hop(2.5e6) < 0.03
    assert min(abs(np.array(base) - hop(1.0e6))) / hop(1.0e6) < 0.03
    # the CLI reads the same override
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "vehicle", str(path), "--param", "tyres.f.k_t=2.5e6",
                        "--json"], capture_output=True, text=True, check=True)
    np.testing.assert_allclose(json.loads(p.stdout)["frequencies_hz"], want, rtol=1e-9)


@pytest.mark.parametrize("params, match", [
    ({"tyres.rear.kt": 1.0}, "params path 'tyres.rear.kt'.*no 'kt'"),
    ({"modules.2.mass": 1.0}, "params path 'modules.2.mass'"),
    ({"tyres.rear.k_t.x": 1.0}, "not a table"),
    ({"modules.1.mass": -5.0}, "mass"),                  # validated like the file itself
])
def test_bad_override(params, match):
    with pytest.raises(ScenarioError, match=match):
        load_vehicle("scania-48t", params)


def test_bad_override_exit_2():
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "vehicle", "scania-48t", "--param", "tyres.rear.kt=1e6"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "tyres.rear.kt" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "vbi_env.cli", "run", str(SCENARIOS / "asvej_beam_scania.toml"),
                        "--set", "vehicles.0.params.modules.7.mass=1.0"], capture_output=True, text=True)
    assert p.returncode == 2 and "modules.7.mass" in p.stderr and "Traceback" not in p.stderr


def test_override_errors_name_the_scenario_line(tmp_path):
    """A bad override value is reported where it was given (the scenario's line,
    or --set), in the one message format of vbi_env.validation."""
    text = (SCENARIOS / "asvej_beam_scania.toml").read_text().replace(
        'type = "scania-48t"', 'type = "scania-48t"\nparams = { "modules.1.mass" = -5.0 }')
    text = text.replace('file = "bridges/asvej_beam.toml"', f'file = "{SCENARIOS / "bridges" / "asvej_beam.toml"}"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    line = text.splitlines().index('params = { "modules.1.mass" = -5.0 }') + 1
    sc = load_scenario(path)
    with pytest.raises(ScenarioError, match=rf"^{path}:{line}: vehicle 'scania-48t' params: modules\.1\.mass = -5\.0: "
                                            r"expected a number > 0$"):
        vehicle_models(sc)
    with pytest.raises(ScenarioError, match=r"^--set: vehicle 'scania-48t' \(scania-48t\.toml\): params path "
                                            r"'modules\.7\.mass' is not in the vehicle data"):
        vehicle_models(load_scenario(SCENARIOS / "asvej_beam_scania.toml", {"vehicles.0.params.modules.7.mass": 1.0}))


def test_a_truck_takes_data_overrides_in_params_only():
    with pytest.raises(ScenarioError, match=r"vehicles\.0\.mass: unknown key \(allowed: .*gap_m.*params"):
        load_scenario(SCENARIOS / "asvej_beam_scania.toml", {"vehicles.0.mass": 1.0})
