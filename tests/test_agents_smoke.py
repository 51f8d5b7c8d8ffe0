"""Smoke training of PPO and SAC on the native batched Crossing-v0 (bounded
steps): they run, log CSV and write checkpoints; the long runs belong to the study."""
from __future__ import annotations

import csv
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
CHEAP = ["--set", "road.approach_length=3", "--set", "free_vibration=0.2", "--env", "crossing",
         "--scenario", str(ROOT / "scenarios" / "asvej_beam_scania.toml"), "--n-envs", "4"]


@pytest.fixture(autouse=True)
def _agents_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "agents"))


@pytest.mark.parametrize("algo, steps", [("ppo", 128), ("sac", 192)])
def test_smoke_training_runs_and_logs(algo, steps, tmp_path):
    module = __import__(f"train_{algo}")
    module.main(CHEAP + ["--steps", str(steps), "--logdir", str(tmp_path), "--checkpoint-every", str(steps // 2)])
    out = tmp_path / f"{algo}-crossing-0"
    assert (out / "final.zip").is_file() and (out / "vecnormalize.pkl").is_file()
    assert list(out.glob("ckpt_*.zip"))
    rows = list(csv.DictReader((out / "progress.csv").open()))
    assert rows and "time/total_timesteps" in rows[0]
    episodes = (out / "monitor.csv").read_text().splitlines()
    assert len(episodes) >= 3                 # header lines + at least one finished episode
    sys.modules.pop(f"train_{algo}", None)
