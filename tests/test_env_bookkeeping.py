"""The closed-loop env's compiled bookkeeping against a second implementation:
the same interval written with whole-array numpy operations (below), driven by
the same random actions on twin episode sets.  Observations, rewards, ends and
infos must agree to 1e-12 (the solver is the same; only the bookkeeping
differs)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import vbi_env
from vbi_env.effects.daf import daf as daf_of, peak_ratio, signed_extremes
from vbi_env.envs.closed_loop import DAF_GUARD, SEGMENT_FIELDS, CrossingEpisodes, StepResult
from vbi_env.envs import bookkeeping

SCENARIO = "asvej_beam_scania_goldhofer"      # a packaged scenario, by name
CHEAP = {"road.approach_length": 3.0, "free_vibration": 0.2}


def _travel(kin, t):
    from vbi_env.coupling.system import travel_state

    return travel_state(kin, t)


def _slope(acc, v0, T, v_min, v_max):
    g = acc / (v0 + np.maximum(acc, 0.0) * T)
    lo, hi = np.log(v_min / v0) / T, np.log(v_max / v0) / T
    return np.clip(g, np.minimum(lo, 0.0), np.maximum(hi, 0.0))


def _time_to_travel(ds, v0, g):
    safe = np.where(g == 0.0, 1.0, g)
    return np.where(g == 0.0, ds / v0, np.log1p(g * ds / v0) / safe)


def _nanmax_rows(values):
    has = np.isfinite(values).any(axis=1)
    return np.where(has, np.max(np.where(np.isfinite(values), values, -np.inf), axis=1), np.nan)


class NumpyEpisodes(CrossingEpisodes):
    """:class:`CrossingEpisodes` with the interval's bookkeeping in numpy."""

    def _knots(self, members, s, v):
        M = self.members
        k = np.minimum(M.n_knots[members], self.knot_capacity - 1)
        M.knots_s[members, k] = s[members]
        M.knots_v[members, k] = v[members]
        M.n_knots[members] = k + 1

    def _numpy_observe(self, s, v):
        M, lay, mon = self.members, self.layout, self.monitor
        ratio = mon.last_force / np.where(self.static_load > 0, self.static_load, 1.0)
        fmin = np.stack([ratio[:, sl].min(axis=1) for sl in self.wheel_slices], axis=1)
        fmax = np.stack([ratio[:, sl].max(axis=1) for sl in self.wheel_slices], axis=1)
        ref = np.where(np.abs(self.reference) > 0, np.abs(self.reference), 1.0)
        obs = np.concatenate([s, v, self.y[:, lay.bridge_q], self.y[:, lay.bridge_v], mon.last_dyn[:, :self.E] / ref,
                              fmin, fmax, (M.t_s - M.t0_s)[:, None]], axis=1)
        low, high = self._bounds
        return np.clip(np.nan_to_num(obs, nan=0.0), low, high).astype(np.float32)

    def step(self, actions):
        from vbi_env.solver.fixed_step import advance

        M, kin, nv = self.members, self.system.kin, self.nv
        actions = np.asarray(actions, float).reshape(self.B, self.n_actions)
        self._first_step_entries(actions)
        # the command
        t_cmd = np.where(M.n_commands > 0, M.t_s + self.dt_s, M.t_s)
        s, v, _ = _travel(kin, t_cmd)
        T = self.control_interval
        acc = np.clip(np.clip(actions[:, :nv], -1.0, 1.0) * self.max_accel, self.acc_low, self.acc_high)
        if self.max_jerk is not None:
            acc = np.clip(acc, M.last_acc_mps2 - self.max_jerk * T, M.last_acc_mps2 + self.max_jerk * T)
        g = np.where(np.isfinite(M.leave_time_s), 0.0, _slope(acc, v, T, self.v_min, self.v_max))
        live = ~M.done
        for f in SEGMENT_FIELDS:
            arr = getattr(kin, f)
            arr[live, :, 0] = arr[live, :, 1]
        kin.seg_t[live, :, 1] = t_cmd[live, None]
        kin.seg_s[live, :, 1] = s[live]
        kin.seg_v[live, :, 1] = v[live]
        kin.seg_a[live, :, 1] = 0.0
        kin.seg_g[live, :, 1] = g[live]
        kin.n_seg[live] = 2
        M.last_acc_mps2[live] = (g * v)[live]
        M.n_commands[live] += 1
        self._knots(np.flatnonzero(live), s, v)
        # the integration
        n = self.steps_per_action
        target = M.n_commands * n - 1
        target = np.where((M.final_steps >= 0) & (M.final_steps <= target + 1), M.final_steps, target)
        M.steps_left[:] = np.where(M.done, 0, np.maximum(target - M.steps_done, 0))
        before = M.steps_left.copy()
        advance(self.system, self.y, M.t_s, n, M.steps_left, self.monitor, None, observe_end=True,
                tail_bridge_only=True)
        M.steps_done[:] += before - M.steps_left
        diverged = np.isfinite(self.monitor.diverged_at) & ~M.done
        s, v, _ = _travel(kin, M.t_s)
        # leave times and the episode's length
        s_leave = self.length_m + self.vehicle_length[None, :]
        new = np.isnan(M.leave_time_s) & (s >= s_leave) & ~M.done[:, None]
        current = s_leave >= kin.seg_s[:, :, 1]
        at = lambda f: np.where(current, getattr(kin, f)[:, :, 1], getattr(kin, f)[:, :, 0])  # noqa: E731
        with np.errstate(invalid="ignore", divide="ignore"):
            tau = _time_to_travel(s_leave - at("seg_s"), at("seg_v"), at("seg_g"))
        M.leave_time_s[:] = np.where(new, at("seg_t") + tau, M.leave_time_s)
        known = np.all(np.isfinite(M.leave_time_s), axis=1) & (M.final_steps < 0) & ~M.done
        for b in np.flatnonzero(known):
            t_end = float(M.leave_time_s[b].max()) + self.scenario.free_vibration_s
            M.final_steps[b] = max(int(math.ceil((t_end - M.t0_s[b]) / self.dt_s - 1e-9)), int(M.steps_done[b]))
        finished = (M.final_steps >= 0) & (M.steps_done >= M.final_steps) & ~M.done
        terminated = finished | diverged
        # the running objective
        m, E = self.monitor, self.E
        st, dyn = signed_extremes(m.dyn_max[:, :E], m.dyn_min[:, :E], m.st_max[:, :E], m.st_min[:, :E])
        dyn = np.where(np.isfinite(dyn), dyn, 0.0)
        st = np.where(np.isfinite(st), st, 0.0)
        guard = np.abs(st) >= DAF_GUARD * np.abs(self.reference)
        dafs = np.where(terminated[:, None] | guard, daf_of(st, dyn), np.nan)
        finite = lambda a: np.where(np.isfinite(a), a, 0.0)  # noqa: E731
        peaks = peak_ratio(finite(m.dyn_max[:, :E]), finite(m.dyn_min[:, :E]), self.reference)
        d, p = _nanmax_rows(dafs[:, self.chosen]), _nanmax_rows(peaks[:, self.chosen])
        objective = np.nan_to_num(d if self.objective == "daf" else p, nan=0.0)
        objective = np.where(diverged, M.prev_objective, objective)
        reward = np.where(diverged | M.done, 0.0, objective - M.prev_objective)
        M.prev_objective[:] = np.where(M.done, M.prev_objective, objective)
        truncated = ~terminated & ~M.done & (M.t_s - M.t0_s >= self.time_limit_s - 1e-9)
        ending = terminated | truncated
        self._knots(np.flatnonzero(ending & ~diverged), s, v)
        info = {"objective": objective, "daf": d, "peak": p, "daf_per_effect": dafs, "speed_kmh": v * 3.6,
                "acceleration_mps2": M.last_acc_mps2.copy(), "time_s": M.t_s.copy(),
                "vehicles_left": np.isfinite(M.leave_time_s).sum(axis=1), "diverged": diverged}
        M.done[:] |= ending
        return StepResult(self._numpy_observe(s, v), reward, terminated, truncated, info)


def _same(a, b, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.array_equal(np.isnan(a), np.isnan(b)), what
    np.testing.assert_allclose(np.nan_to_num(a), np.nan_to_num(b), rtol=1e-12, atol=1e-12, err_msg=what)


@pytest.mark.parametrize("kw", [dict(control_interval=0.2, randomize=True),
                                dict(control_interval=0.1, max_jerk=15.0, objective="peak", randomize=True)])
def test_compiled_bookkeeping_equals_numpy(kw):
    """Twin episode sets (3 members, random speeds, entry delays and commands,
    resets as members finish): every step's observations, rewards, ends and
    infos, and the knots of the replayed speed profiles agree."""
    sc = vbi_env.load_scenario(SCENARIO, CHEAP)
    compiled, reference = CrossingEpisodes(sc, 3, **kw), NumpyEpisodes(sc, 3, **kw)
    rngs = lambda: [np.random.default_rng(s) for s in (1, 2, 3)]  # noqa: E731
    np.testing.assert_array_equal(compiled.reset(range(3), rngs()), reference.reset(range(3), rngs()))
    actions = np.random.default_rng(5).uniform(-1, 1, (600, 3, compiled.n_actions))
    ended = 0
    for a in actions:
        c, r = compiled.step(a), reference.step(a)
        _same(c.obs, r.obs, "obs")
        _same(c.reward, r.reward, "reward")
        np.testing.assert_array_equal(c.terminated, r.terminated)
        np.testing.assert_array_equal(c.truncated, r.truncated)
        for key, value in r.info.items():
            _same(c.info[key], value, key)
        idx = np.flatnonzero(c.terminated | c.truncated)
        for b in idx:                           # the knots of the replay's speed profiles
            cm, rm = compiled.members, reference.members
            assert cm.n_knots[b] == rm.n_knots[b]
            _same(cm.knots_s[b, :cm.n_knots[b]], rm.knots_s[b, :rm.n_knots[b]], "knot travel")
            _same(cm.knots_v[b, :cm.n_knots[b]], rm.knots_v[b, :rm.n_knots[b]], "knot speed")
            ended += 1
        if idx.size:
            _same(compiled.reset(idx, [np.random.default_rng(7)] * idx.size),
                  reference.reset(idx, [np.random.default_rng(7)] * idx.size), "reset obs")
        if ended >= 6:
            break
    assert ended >= 6


def test_travel_slope_keeps_the_speed_in_its_bounds():
    """The slope of a command realises the acceleration at the start of the
    interval, g v0 = a / (1 + max(a, 0) T / v0), and stops at the speed limits:
    v0 e^{g T} lands on v_max (v_min) when the command would pass it."""
    T, v0 = 0.1, 20.0
    g = bookkeeping.travel_slope(1.0, v0, T, 5.0, 30.0)
    assert g * v0 == pytest.approx(1.0 / (1.0 + T / v0), rel=1e-15)
    assert v0 * math.exp(bookkeeping.travel_slope(1e3, v0, T, 5.0, 21.0) * T) == pytest.approx(21.0, rel=1e-14)
    assert v0 * math.exp(bookkeeping.travel_slope(-1e3, v0, T, 19.0, 30.0) * T) == pytest.approx(19.0, rel=1e-14)
    # dv/ds = g: covering ds takes log(1 + g ds / v0) / g, and ds / v0 at g = 0
    assert bookkeeping.time_to_travel(10.0, v0, 0.0) == 0.5
    gs = 0.05
    tau = bookkeeping.time_to_travel(10.0, v0, gs)
    assert v0 * math.expm1(gs * tau) / gs == pytest.approx(10.0, rel=1e-14)
