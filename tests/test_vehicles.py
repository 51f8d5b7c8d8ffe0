"""Vehicles (model-spec section 2): assembly, hinge elimination, static loads, simple vehicles."""
import copy
import json
import pathlib
import tomllib

import numpy as np
import pytest
import scipy.linalg

from vbi_env.errors import ScenarioError
from vbi_env.vehicles import (VehicleModel, assemble, builtin_vehicle_names, describe_vehicle, load_vehicle,
                              natural_frequencies_hz)
from vbi_env.vehicles.assembly import full_system
from vbi_env.vehicles.schema import parse_vehicle
from vbi_env.vehicles.static_loads import G_MPS2

DATA = pathlib.Path(__file__).resolve().parents[1] / "vbi_env" / "data" / "vehicles"
TRUCKS = ("scania-48t", "goldhofer-106t")


def truck_data(name: str) -> dict:
    with open(DATA / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


def spec(name: str):
    return parse_vehicle(truck_data(name), name)


def index(model: VehicleModel, dof: str) -> int:
    return model.dof_names.index(dof)


# --------------------------------------------------------------------------- structure
def test_builtin_names():
    assert set(builtin_vehicle_names()) >= {"scania-48t", "goldhofer-106t", "force", "mass", "sprung-mass"}


@pytest.mark.parametrize("name, n_dof, n_wheels", [("scania-48t", 17, 12), ("goldhofer-106t", 27, 22)])
def test_dof_and_wheel_counts(name, n_dof, n_wheels):
    model = load_vehicle(name)
    assert model.n_dof == n_dof and len(model.dof_names) == n_dof
    assert model.n_wheels == n_wheels and len(model.wheel_names) == n_wheels
    assert model.mass_matrix.shape == (n_dof, n_dof)
    assert model.spring_B.shape[1] == model.wheel_B.shape[1] == n_dof
    assert model.n_springs == model.spring_k_N_per_m.size == model.spring_F_comp_N.size
    assert "tractor/pitch" not in model.dof_names  # the dependent DOF (front module pitch)
    assert {"trailer/heave", "trailer/pitch", "trailer/roll", "tractor/heave", "tractor/roll"} <= set(model.dof_names)
    assert model.wheel_names[0] == "tractor/axle1/left" and model.wheel_names[1] == "tractor/axle1/right"


def test_names_and_numbering():
    gold = load_vehicle("goldhofer-106t")
    assert "trailer/axle8/right/heave" in gold.dof_names
    assert gold.wheel_names[-1] == "trailer/axle8/right"
    # axle1 is the foremost axle of its module whatever the file order
    data = truck_data("scania-48t")
    data["modules"][1]["axles"].reverse()
    assert assemble(data, "x").wheel_names == load_vehicle("scania-48t").wheel_names


@pytest.mark.parametrize("name", TRUCKS)
def test_hinge_constraint_holds_for_T(name):
    full = full_system(spec(name))
    assert full.C.shape == (1, full.T.shape[0])
    np.testing.assert_allclose(full.C @ full.T, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(full.T) == full.T.shape[1]  # T spans the whole constrained space


def test_wheel_positions_from_front_axle():
    sc = load_vehicle("scania-48t")
    xi = sc.wheel_xi_m[::2]  # one per axle
    # tractor axle spacings 2.35 / 3.70 (paper table 2.2), trailer axles 1.56 apart,
    # trailer CG at -(1.80 + 5.61) m from the tractor CG
    np.testing.assert_allclose(xi, [0.0, -2.35, -3.70, -1.25 - 7.41 - 1.64, -1.25 - 7.41 - 3.20, -1.25 - 7.41 - 4.76],
                               atol=1e-12)
    np.testing.assert_allclose(sc.wheel_eta_m[:2], [0.9, -0.9])
    gold = load_vehicle("goldhofer-106t")
    np.testing.assert_allclose(gold.wheel_xi_m[[0, 2, 4]], [0.0, -2.75, -4.10], atol=1e-12)  # paper table 2.5
    np.testing.assert_allclose(np.diff(gold.wheel_xi_m[6::2]), -1.36, atol=1e-12)
    assert sc.length_m == pytest.approx(13.42) and gold.length_m == pytest.approx(1.39 + 1.99 + 9.45 + 6.85)


@pytest.mark.parametrize("name", TRUCKS)
def test_rigid_body_motion_stretches_no_spring(name):
    """Heave / pitch / roll of the whole vehicle as one rigid body: a hand-built motion that
    satisfies the hinge must give zero spring extensions and the expected wheel heaves."""
    s = spec(name)
    full = full_system(s)
    model = load_vehicle(name)
    X = s.module_positions_m()
    h, th, ph = 0.01, 0.002, -0.003
    q = np.zeros(len(full.dof_names))
    for m, x_m in zip(s.modules, X):
        q[full.dof_names.index(f"{m.name}/heave")] = h + x_m * th
        q[full.dof_names.index(f"{m.name}/pitch")] = th
        q[full.dof_names.index(f"{m.name}/roll")] = ph
    for a, j in zip(s.axles, s.axle_module):
        x_a = X[j] + a.xi_m
        if a.kind == "solid":
            q[full.dof_names.index(f"{a.name}/heave")] = h + x_a * th
            q[full.dof_names.index(f"{a.name}/roll")] = ph
        else:
            for side, eta in zip(a.tyre_names, a.tyre_eta_m):
                q[full.dof_names.index(f"{a.name}/{side}/heave")] = h + x_a * th + eta * ph
    np.testing.assert_allclose(full.C @ q, 0.0, atol=1e-15)
    q_red = q[full.independent]
    np.testing.assert_allclose(full.T @ q_red, q, atol=1e-15)
    np.testing.assert_allclose(model.spring_B @ q_red, 0.0, atol=1e-15)
    front_axle_x = max(X[j] + a.xi_m for a, j in zip(s.axles, s.axle_module))
    expected = h + (model.wheel_xi_m + front_axle_x) * th + model.wheel_eta_m * ph
    np.testing.assert_allclose(model.wheel_B @ q_red, expected, atol=1e-15)


def test_scania_mass_matrix_matches_paper_appendix_A():
    """Appendix A of the paper (module 1 = trailer, 2 = tractor; I = pitch inertia).
    The paper's pitch is nose-down positive (z_s = z - l theta), ours nose-up: entries
    coupling one pitch with a heave change sign."""
    m = load_vehicle("scania-48t")
    M = m.mass_matrix
    M1, I1, J1 = 39400.0, 425520.0, 20488.0
    M2, I2, J2 = 4500.0, 41111.0, 4604.0
    a1, b1 = 5.61, 1.80
    z1, t1, p1, z2, p2 = (index(m, d) for d in ("trailer/heave", "trailer/pitch", "trailer/roll",
                                                 "tractor/heave", "tractor/roll"))
    paper = {  # (i, j): value in the paper's convention, sign of our theta_1 applied below
        (z1, z1): M1 + I2 / b1**2, (z1, t1): -a1 / b1**2 * I2, (z1, z2): -I2 / b1**2,
        (t1, t1): I1 + a1**2 / b1**2 * I2, (t1, z2): a1 / b1**2 * I2,
        (z2, z2): M2 + I2 / b1**2, (p1, p1): J1, (p2, p2): J2,
    }
    sign = np.ones(m.n_dof)
    sign[t1] = -1.0  # theta_paper = -theta_ours
    expected = np.zeros_like(M)
    for (i, j), v in paper.items():
        expected[i, j] = expected[j, i] = v * sign[i] * sign[j]
    axle_dofs = [i for i, n in enumerate(m.dof_names) if "/axle" in n]
    for i in axle_dofs:
        name = m.dof_names[i]
        is_rear_tractor = name.startswith("tractor/axle2") or name.startswith("tractor/axle3")
        expected[i, i] = ({"heave": 1300.0, "roll": 1000.0} if is_rear_tractor
                          else {"heave": 700.0, "roll": 600.0})[name.rsplit("/", 1)[1]]
    np.testing.assert_allclose(M, expected, rtol=1e-12, atol=1e-9)


def test_scania_spring_kinematics_match_paper_eq_19():
    """Trailer spring extension z_1 - l*theta_p + w*phi_1/2 - z_a - w*phi_a/2 (eq. 19), theta_p = -theta."""
    m = load_vehicle("scania-48t")
    B = m.spring_B
    row = B[6]  # trailer/axle1 (xi = -1.64), left spring
    expected = np.zeros(m.n_dof)
    expected[index(m, "trailer/heave")] = 1.0
    expected[index(m, "trailer/pitch")] = -1.64
    expected[index(m, "trailer/roll")] = 0.8
    expected[index(m, "trailer/axle1/heave")] = -1.0
    expected[index(m, "trailer/axle1/roll")] = -0.8
    np.testing.assert_allclose(row, expected, atol=1e-15)
    # a tractor spring sees the eliminated tractor pitch theta_2 = (z_2 - z_1 - a1 theta_1) / b1
    row = B[0]  # tractor/axle1 (xi = 1.25), left
    th2 = np.zeros(m.n_dof)
    th2[[index(m, "tractor/heave"), index(m, "trailer/heave"), index(m, "trailer/pitch")]] = [1 / 1.8, -1 / 1.8,
                                                                                             -5.61 / 1.8]
    expected = 1.25 * th2
    expected[index(m, "tractor/heave")] += 1.0
    expected[index(m, "tractor/roll")] = 0.8
    expected[index(m, "tractor/axle1/heave")] = -1.0
    expected[index(m, "tractor/axle1/roll")] = -0.8
    np.testing.assert_allclose(row, expected, atol=1e-15)


@pytest.mark.parametrize("name", TRUCKS)
def test_stiffness_equilibrium_under_gravity(name):
    """Independent check of K (springs, tyres, hinge elimination by virtual work): the vehicle
    settling under its weight on a rigid road has tyre forces that sum to the weight and
    balance the weight's pitch moment about the front axle."""
    m = load_vehicle(name)
    s = spec(name)
    full = full_system(s)
    X = s.module_positions_m()
    front = max(X[j] + a.xi_m for a, j in zip(s.axles, s.axle_module))
    f_full, x_of = np.zeros(len(full.dof_names)), {}
    for mod, x_m in zip(s.modules, X):
        i = full.dof_names.index(f"{mod.name}/heave")
        f_full[i], x_of[i] = -mod.mass_kg * G_MPS2, x_m - front
    for a, j in zip(s.axles, s.axle_module):
        for name_ in [n for n in full.dof_names if n.startswith(a.name + "/") and n.endswith("heave")]:
            i = full.dof_names.index(name_)
            f_full[i], x_of[i] = -a.mass_kg * G_MPS2, X[j] + a.xi_m - front
    q = np.linalg.solve(m.stiffness_matrix(), full.T.T @ f_full)
    tyre = -m.tyre_k_N_per_m * (m.wheel_B @ q)          # upward ground force on each tyre
    weight = m.total_mass_kg * G_MPS2
    assert tyre.sum() == pytest.approx(weight, rel=1e-10)
    weight_moment = sum(f_full[i] * x for i, x in x_of.items())
    assert (tyre * m.wheel_xi_m).sum() == pytest.approx(-weight_moment, rel=1e-10)


# --------------------------------------------------------------------------- static loads
EXPECTED_KG = {
    "scania-48t": ({"tractor/axle1": 3222, "tractor/axle2": 9444, "tractor/axle3": 9444,
                    "trailer/axle1": 9063, "trailer/axle2": 9063, "trailer/axle3": 9063}, 14311, 49300),
    "goldhofer-106t": (dict({"tractor/axle1": 4011, "tractor/axle2": 10674, "tractor/axle3": 10674},
                            **{f"trailer/axle{k}": 10080 for k in range(1, 9)}), 16858, 106000),
}


@pytest.mark.parametrize("name", TRUCKS)
def test_static_loads_match_model_spec(name):
    axles, kingpin, total = EXPECTED_KG[name]
    m = load_vehicle(name)
    assert set(m.axle_loads_kg) == set(axles)
    for axle, kg in axles.items():
        assert m.axle_loads_kg[axle] == pytest.approx(kg, abs=1.0), axle
    assert m.hinge_loads_kg["fifth_wheel"] == pytest.approx(kingpin, abs=1.0)
    assert m.total_mass_kg == pytest.approx(total)
    assert m.static_load_N.sum() == pytest.approx(total * G_MPS2, rel=1e-12)
    assert sum(m.axle_loads_kg.values()) == pytest.approx(total, rel=1e-12)
    assert np.all(m.static_load_N > 0)
    # each axle's load split equally between its tyres
    np.testing.assert_allclose(m.static_load_N[0::2], m.static_load_N[1::2])


def test_explicit_consistent_loads_accepted():
    model = load_vehicle("scania-48t")
    data = truck_data("scania-48t")
    loads = model.axle_loads_kg
    for mod in data["modules"]:
        order = sorted(range(len(mod["axles"])), key=lambda i: -mod["axles"][i]["xi"])
        for k, i in enumerate(order, start=1):
            mod["axles"][i]["static_load_kg"] = loads[f"{mod['name']}/axle{k}"]
    explicit = assemble(data, "explicit")
    np.testing.assert_allclose(explicit.static_load_N, model.static_load_N, rtol=1e-12)
    assert explicit.hinge_loads_kg["fifth_wheel"] == pytest.approx(model.hinge_loads_kg["fifth_wheel"], rel=1e-9)


def test_explicit_paper_loads_rejected():
    """The paper's table 2.3 loads (5249 / 2 x 9446 / 3 x 7953) do not balance its geometry."""
    data = truck_data("scania-48t")
    paper = {"tractor": [5249, 9446, 9446], "trailer": [7953, 7953, 7953]}
    for mod in data["modules"]:
        for axle, load in zip(mod["axles"], paper[mod["name"]]):
            axle["static_load_kg"] = float(load)
    with pytest.raises(ScenarioError, match="not in equilibrium.*49300"):
        assemble(data, "paper-loads")


def test_explicit_loads_off_by_a_little_rejected():
    model = load_vehicle("goldhofer-106t")
    data = truck_data("goldhofer-106t")
    for mod in data["modules"]:
        order = sorted(range(len(mod["axles"])), key=lambda i: -mod["axles"][i]["xi"])
        for k, i in enumerate(order, start=1):
            mod["axles"][i]["static_load_kg"] = model.axle_loads_kg[f"{mod['name']}/axle{k}"]
    # move 1 kg from the first to the last trailer line: sum unchanged, moment off
    trailer = data["modules"][1]["axles"]
    trailer[0]["static_load_kg"] += 1.0
    trailer[-1]["static_load_kg"] -= 1.0
    with pytest.raises(ScenarioError, match="pitch moment"):
        assemble(data, "shifted")


def test_partial_explicit_loads_rejected():
    data = truck_data("scania-48t")
    data["modules"][0]["axles"][0]["static_load_kg"] = 3222.0
    with pytest.raises(ScenarioError, match="every axle or for none"):
        assemble(data, "partial")


def test_indeterminate_and_inconsistent_groups_rejected():
    data = truck_data("scania-48t")
    for mod in data["modules"]:
        for axle in mod["axles"]:
            axle.pop("group")
    with pytest.raises(ScenarioError, match="indeterminate"):
        assemble(data, "no-groups")
    for mod in data["modules"]:
        for axle in mod["axles"]:
            axle["group"] = "all"
    with pytest.raises(ScenarioError, match="equal loads within each load-sharing group"):
        assemble(data, "one-group")


# --------------------------------------------------------------------------- frequencies
@pytest.mark.parametrize("name", TRUCKS)
def test_frequencies_physically_sane(name):
    m = load_vehicle(name)
    f = natural_frequencies_hz(m)
    assert f.size == m.n_dof and np.all(np.diff(f) >= 0) and f[0] > 0
    _, modes = scipy.linalg.eigh(m.stiffness_matrix(), m.mass_matrix)
    body = [i for i, n in enumerate(m.dof_names) if "/axle" not in n]
    energy = modes * (m.mass_matrix @ modes)                          # kinetic energy fractions
    body_share = energy[body].sum(axis=0)
    heave_pitch = [i for i in body if not m.dof_names[i].endswith("roll")]
    bounce = [k for k in range(m.n_dof) if body_share[k] > 0.5 and energy[heave_pitch, k].sum() > 0.5]
    roll = [k for k in range(m.n_dof) if body_share[k] > 0.5 and k not in bounce]
    hop = [k for k in range(m.n_dof) if body_share[k] <= 0.5]
    assert len(bounce) == 3 and len(roll) == 2 and len(hop) == m.n_dof - 5
    assert np.all((f[bounce] > 1.0) & (f[bounce] < 3.0)), f[bounce]     # body bounce / pitch
    assert np.all((f[roll] > 0.5) & (f[roll] < 3.0)), f[roll]           # body roll
    assert np.all((f[hop] > 8.0) & (f[hop] < 20.0)), f[hop]             # axle hop / tramp


def test_describe_vehicle_is_json_ready():
    d = describe_vehicle(load_vehicle("scania-48t"))
    assert {"n_dof", "total_mass_kg", "axle_loads_kg", "hinge_loads_kg", "frequencies_hz"} <= set(d)
    assert d["n_dof"] == 17 and len(d["frequencies_hz"]) == 17
    json.dumps(d)
    assert describe_vehicle(load_vehicle("force", {"force": 1e5}))["frequencies_hz"] == []


# --------------------------------------------------------------------------- simple vehicles
def test_force_vehicle():
    m = load_vehicle("force", {"force": 100e3})
    assert m.n_dof == 0 and m.n_wheels == 1 and m.n_springs == 0
    assert m.static_load_N[0] == 100e3 and m.tyre_k_N_per_m[0] == 0 and m.tyre_c_Ns_per_m[0] == 0
    assert m.wheel_xi_m[0] == 0 and m.wheel_eta_m[0] == 0
    assert m.max_speed_mps == pytest.approx(1000 / 3.6)
    assert natural_frequencies_hz(m).size == 0


def test_mass_vehicle():
    m = load_vehicle("mass", {"mass": 2000.0})
    assert m.n_dof == 1 and m.static_load_N[0] == pytest.approx(2000 * G_MPS2)
    assert natural_frequencies_hz(m)[0] == pytest.approx(100.0)   # default penalty contact
    stiff = load_vehicle("mass", {"mass": 2000.0, "contact_stiffness": 1e10, "max_speed_kmh": 120})
    assert natural_frequencies_hz(stiff)[0] == pytest.approx(np.sqrt(1e10 / 2000) / (2 * np.pi))
    assert stiff.max_speed_mps == pytest.approx(120 / 3.6)


def test_sprung_mass_massless_wheel_frequency_exact():
    mv, kv = 5750.0, 1595e3                                          # Yang & Yau (1997)
    m = load_vehicle("sprung-mass", {"mass": mv, "stiffness": kv})
    assert m.n_dof == 1 and m.n_springs == 0
    assert m.tyre_k_N_per_m[0] == kv and m.tyre_c_Ns_per_m[0] == 0.0
    assert natural_frequencies_hz(m)[0] == pytest.approx(np.sqrt(kv / mv) / (2 * np.pi), rel=1e-14)
    assert m.static_load_N[0] == pytest.approx(mv * G_MPS2)


def test_sprung_mass_with_wheel_mass():
    p = {"mass": 5000.0, "stiffness": 1e6, "damping": 1e4, "wheel_mass": 500.0, "tyre_stiffness": 4e6}
    m = load_vehicle("sprung-mass", p)
    assert m.n_dof == 2 and m.dof_names == ("body/heave", "wheel/heave")
    K_hand = np.array([[1e6, -1e6], [-1e6, 1e6 + 4e6]])
    np.testing.assert_allclose(m.stiffness_matrix(), K_hand)
    np.testing.assert_allclose(m.damping_matrix(), [[1e4, -1e4], [-1e4, 1e4]])
    w2 = np.linalg.eigvals(np.linalg.solve(np.diag([5000.0, 500.0]), K_hand))
    np.testing.assert_allclose(natural_frequencies_hz(m), np.sort(np.sqrt(w2)) / (2 * np.pi))
    assert m.static_load_N[0] == pytest.approx(5500 * G_MPS2) and m.total_mass_kg == pytest.approx(5500)


@pytest.mark.parametrize("kind, params, match", [
    ("force", {}, "force"),
    ("force", {"force": -1.0}, "force"),
    ("force", {"force": 1e5, "mass": 3.0}, "vehicle 'force': mass: unknown key"),
    ("mass", {"mass": "heavy"}, "mass"),
    ("mass", {"mass": 0.0}, "mass"),
    ("sprung-mass", {"mass": 1.0}, "stiffness"),
    ("sprung-mass", {"mass": 1.0, "stiffness": 1.0, "damping": -1.0}, "damping"),
    ("sprung-mass", {"mass": 1.0, "stiffness": 1.0, "max_speed_kmh": 0}, "max_speed_kmh"),
    ("scania-48t", {"mass": 1.0}, "params path 'mass' is not in the vehicle data"),
])
def test_simple_vehicle_param_errors(kind, params, match):
    with pytest.raises(ScenarioError, match=match):
        load_vehicle(kind, params)


# --------------------------------------------------------------------------- loading and validation
def test_load_from_path(tmp_path):
    (tmp_path / "sub").mkdir()
    text = (DATA / "scania-48t.toml").read_text().replace('name = "scania-48t"', 'name = "my-truck"')
    (tmp_path / "sub" / "truck.toml").write_text(text)
    m = load_vehicle("sub/truck.toml", base_dir=tmp_path)
    assert m.name == "my-truck" and m.n_dof == 17
    with pytest.raises(ScenarioError, match="not found"):
        load_vehicle("sub/missing.toml", base_dir=tmp_path)
    (tmp_path / "bad.toml").write_text("modules = [[[")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_vehicle("bad.toml", base_dir=tmp_path)


def test_unknown_type():
    with pytest.raises(ScenarioError, match="unknown vehicle type 'lorry'"):
        load_vehicle("lorry")


def _mutated(name, fn):
    data = copy.deepcopy(truck_data(name))
    fn(data)
    return data


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.update(colour="red"), "colour: unknown key"),
    (lambda d: d["modules"][1].update(payload=3), r"modules\.1\.payload: unknown key"),
    (lambda d: d["modules"][0]["axles"][0].update(eta=[1.0]), r"modules\.0\.axles\.0\.eta: unknown key"),
    (lambda d: d["modules"][0].update(mass=-4500.0), r"modules\.0\.mass = -4500\.0: expected a number > 0"),
    (lambda d: d["modules"][1]["axles"][2].update(mass=-1.0), r"axles\.2\.mass"),
    (lambda d: d["modules"][0]["axles"][0].update(kind="tandem"), "kind = 'tandem': expected one of 'solid', 'wheel'"),
    (lambda d: d["modules"][0]["axles"][0].update(suspension="hydro"), "suspension = 'hydro': expected a set defined in"),
    (lambda d: d["suspensions"]["leaf"].update(k_s="stiff"), "k_s = 'stiff': expected a number"),
    (lambda d: d["tyres"]["rear"].pop("k_t"), r"tyres\.rear\.k_t is missing"),
    (lambda d: d["hinges"][0].update(rear="dolly"), "rear = 'dolly': expected a module name"),
    (lambda d: d.pop("hinges"), "need 1 hinges"),
    (lambda d: d.pop("max_speed_kmh"), "max_speed_kmh"),
    (lambda d: d["modules"][1].update(name="tractor"), "two modules"),
])
def test_invalid_vehicle_data(mutate, match):
    with pytest.raises(ScenarioError, match=match):
        assemble(_mutated("scania-48t", mutate), "broken")


def test_single_module_vehicle_without_hinges():
    """A rigid two-axle lorry: one module, no hinge, 3 + 2*2 = 7 DOF."""
    data = truck_data("scania-48t")
    data["modules"] = data["modules"][:1]
    data["modules"][0]["axles"] = data["modules"][0]["axles"][:2]
    data["hinges"] = []
    m = assemble(data, "rigid")
    assert m.n_dof == 7 and m.hinge_loads_kg == {}
    # lever rule: the body (at the CG) splits by 1.10 / 2.35 onto the front axle, which also carries its own mass
    assert m.axle_loads_kg["tractor/axle1"] == pytest.approx(4500 * 1.10 / 2.35 + 700)
    assert sum(m.axle_loads_kg.values()) == pytest.approx(4500 + 700 + 1300)


def test_three_module_chain():
    """A B-double style chain tractor - trailer - trailer2: two hinges, two dependent pitches."""
    data = truck_data("scania-48t")
    second = copy.deepcopy(data["modules"][1])
    second["name"] = "trailer2"
    for axle in second["axles"]:
        axle["group"] = "trailer2"
    data["modules"][1]["axles"] = data["modules"][1]["axles"][:2]
    data["modules"].append(second)
    data["hinges"].append({"name": "coupling", "front": "trailer", "rear": "trailer2",
                           "xi_front": -6.0, "xi_rear": 5.61})
    s = parse_vehicle(data, "chain")
    full = full_system(s)
    np.testing.assert_allclose(full.C @ full.T, 0.0, atol=1e-12)
    m = assemble(data, "chain")
    assert m.n_dof == 9 + 2 * 8 - 2
    assert "tractor/pitch" not in m.dof_names and "trailer/pitch" not in m.dof_names
    assert m.static_load_N.sum() == pytest.approx(m.total_mass_kg * G_MPS2, rel=1e-12)
    assert set(m.hinge_loads_kg) == {"fifth_wheel", "coupling"}
