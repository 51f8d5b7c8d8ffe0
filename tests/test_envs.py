"""The gymnasium environments: API checks, seeding, vector env = single envs."""
import pathlib
import warnings

import gymnasium as gym
import numpy as np
import pytest

import vbi_env
from vbi_env.envs.crossing import CrossingEnv
from vbi_env.envs.search import ScenarioSearchEnv
from vbi_env.search.space import SearchSpace, params_to_scenario
from vbi_env.envs.vector import SB3ScenarioSearchVecEnv, ScenarioSearchVectorEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "vbi_env" / "data" / "scenarios" / "asvej_beam_scania_goldhofer.toml"
CHEAP = {"road.approach_length": 3.0, "free_vibration": 0.2}


@pytest.fixture(scope="module")
def sc():
    return vbi_env.load_scenario(SCENARIO, CHEAP)


def test_search_env_checks(sc):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = ScenarioSearchEnv(sc)
    check_env(env, skip_render_check=True)
    sb3_check(ScenarioSearchEnv(sc), warn=False)


def test_search_env_make_and_step(sc):
    env = gym.make("vbi_env/ScenarioSearch-v0", scenario=sc)
    obs, _ = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert term and not trunc
    space = SearchSpace.from_scenario(sc)
    assert info["params"] == {k: pytest.approx(0.5 * (lo + hi)) for k, lo, hi in zip(space.keys, space.low, space.high)}
    direct = vbi_env.simulate(params_to_scenario(env.unwrapped.base, space.to_physical(np.zeros(space.dim))),
                              record_history=False)
    assert r == direct.objective and info["daf"] == direct.objective
    assert set(info["daf_per_effect"]) == {e["name"] for e in direct.effects}


def test_default_search_space():
    sc = vbi_env.load_scenario(ROOT / "vbi_env" / "data" / "scenarios" / "asvej_beam_scania_scania_same.toml")
    if sc.search.params:
        pytest.skip("scenario has [search.params]")
    space = SearchSpace.from_scenario(sc)
    n = len(sc.vehicles)
    assert len(space.keys) == 2 * n - 1
    assert space.low[0] == 10.0 and space.keys[n] == "vehicles.1.entry_time" and space.high[n] == 3.0


def test_vector_env_equals_single_envs(sc):
    venv = ScenarioSearchVectorEnv(sc, num_envs=3)
    venv.reset(seed=0)
    acts = np.array([[-1, 0.2, 0.5], [0.3, -0.4, 1.0], [1, 1, -1]], np.float32)
    obs, rew, term, trunc, infos = venv.step(acts)
    assert obs.shape == (3, 1) and term.all() and not trunc.any()
    env = ScenarioSearchEnv(sc)
    for i, a in enumerate(acts):
        env.reset()
        _, r, _, _, info = env.step(a)
        # a member of a batched block (SIMD lanes) and a lone crossing (scalar
        # kernel) agree to round-off; batch composition never matters (test_solver)
        assert rew[i] == pytest.approx(r, rel=1e-12)
        assert infos["final_info"][i]["daf_per_effect"] == pytest.approx(info["daf_per_effect"], rel=1e-12)
    sb3 = SB3ScenarioSearchVecEnv(vector_env=venv)
    sb3.reset()
    sb3.step_async(acts)
    o, r2, dones, sinfo = sb3.step_wait()
    assert np.allclose(r2, rew) and dones.all() and "terminal_observation" in sinfo[0]


def test_crossing_env_checks(sc):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(CrossingEnv(sc, randomize=True), skip_render_check=True)
        sb3_check(CrossingEnv(sc), warn=False)


def _episode(env, seed, policy):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, obs_list, n = 0.0, [obs], 0
    while True:
        a = policy(env)
        obs, r, term, trunc, info = env.step(a)
        total += r
        obs_list.append(obs)
        n += 1
        if term or trunc:
            return total, np.array(obs_list), info, term


def test_crossing_zero_action_matches_open_loop(sc):
    env = gym.make("vbi_env/Crossing-v0", scenario=sc)
    ret, obs, info, term = _episode(env, 0, lambda e: np.zeros(e.action_space.shape, np.float32))
    assert term
    ref = vbi_env.simulate(sc, record_history=False)
    assert ret == pytest.approx(ref.objective, rel=1e-9)
    assert info["objective"] == pytest.approx(ret, rel=1e-12)
    assert env.observation_space.contains(obs[-1])


def test_crossing_free_vibration_is_the_bridge_alone():
    """Once every vehicle is past the deck the episode integrates the bridge
    alone: the wheel-force ratios hold, the modes keep moving, and the return
    equals the objective of the crossing integrated with its vehicles to the
    end (a recorded history always integrates the whole state)."""
    sc = vbi_env.load_scenario(SCENARIO, {**CHEAP, "free_vibration": 0.6})
    env = CrossingEnv(sc, control_interval=0.1)
    obs, _ = env.reset(seed=0)
    nv, n_modes = env.episodes.nv, env.episodes.layout.n_modes
    rows, left, total = [obs], [0], 0.0
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
        rows.append(obs)
        left.append(info["vehicles_left"])
        total += r
        if term or trunc:
            break
    assert term
    rows, left = np.array(rows), np.array(left)
    after = rows[left == nv]
    assert len(after) >= 4
    forces = slice(2 * nv + 2 * n_modes + env.episodes.E, 2 * nv + 2 * n_modes + env.episodes.E + 2 * nv)
    assert np.ptp(after[1:, forces], axis=0).max() == 0.0          # held from the hand-over on
    assert np.ptp(after[:, 2 * nv:2 * nv + n_modes], axis=0).min() > 0.0    # the deck still vibrates
    full = vbi_env.simulate(sc, record_history=True)
    assert total == pytest.approx(full.objective, rel=1e-12)


def test_crossing_seeded_episodes_identical(sc):
    env = CrossingEnv(sc, randomize=True, control_interval=0.2)
    a = _episode(env, 7, lambda e: e.action_space.sample())
    b = _episode(env, 7, lambda e: e.action_space.sample())
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    c = _episode(env, 8, lambda e: e.action_space.sample())
    assert not np.array_equal(a[1][0], c[1][0])          # other initial speeds
    assert a[0] == pytest.approx(a[2]["objective"], rel=1e-12)   # return = final objective


def test_crossing_speed_limits(sc):
    env = CrossingEnv(sc, control_interval=0.5, v_min_kmh=20.0, v_max_kmh=70.0)
    env.reset(seed=0)
    for _ in range(6):
        _, _, term, trunc, info = env.step(np.ones(env.action_space.shape, np.float32))
        assert all(20.0 - 1e-6 <= v <= 70.0 + 1e-6 for v in info["speed_kmh"])
        if term or trunc:
            break


def test_crossing_env_records_an_episode(tmp_path):
    """`record_path` writes the episode's rerun recording at its end."""
    import gymnasium

    import vbi_env  # noqa: F401  (registers the envs)
    from vbi_env.scenario import scenario_from_dict

    sc = scenario_from_dict({
        "name": "env-record", "free_vibration": 0.1,
        "bridge": {"model": "beam", "spans": [10.0], "EI": 1e10, "mass_per_length": 2e4, "width": 6.0, "n_modes": 2},
        "road": {"profile": "smooth", "approach_length": 2.0}, "solver": {"dt": 0.002},
        "vehicles": [{"type": "sprung-mass", "mass": 5000.0, "stiffness": 2e6, "speed_kmh": 72.0}]})
    env = gymnasium.make("vbi_env/Crossing-v0", scenario=sc, control_interval=0.1,
                         record_path=str(tmp_path / "ep{episode}.rrd"))
    env.reset(seed=0)
    done, info = False, {}
    while not done:
        _, _, term, trunc, info = env.step(env.action_space.sample() * 0)
        done = term or trunc
    assert info["recording"].endswith("ep0.rrd")
    assert (tmp_path / "ep0.rrd").stat().st_size > 1000
