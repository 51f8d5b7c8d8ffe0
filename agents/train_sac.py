"""Train SAC (stable-baselines3) on a vbi_env environment.

    python agents/train_sac.py --env search   --steps 500
    python agents/train_sac.py --env crossing --scenario scenarios/asvej_beam_scania.toml --steps 20000

``crossing`` trains on the native batched closed loop (``--n-envs`` members).
Writes ``logs/sac-<env>-<seed>/``: ``progress.csv``, ``monitor.csv``,
checkpoints ``ckpt_*.zip`` and ``final.zip``.
"""
from __future__ import annotations

from _common import make_env, overrides, parser, run_dir, train


def main(argv=None):
    p = parser(__doc__, steps=500, checkpoint_every=500)
    p.add_argument("--n-envs", type=int, default=8)
    a = p.parse_args(argv)

    from stable_baselines3 import SAC

    out = run_dir(a.logdir, "sac", a.env, a.seed)
    env = make_env(a.env, a.scenario, a.n_envs, out, overrides(a.set))
    gamma = 0.0 if a.env == "search" else 0.99
    model = SAC("MlpPolicy", env, seed=a.seed, verbose=0, device="cpu", gamma=gamma,
                learning_starts=min(100, a.steps // 4), batch_size=min(256, max(a.steps // 4, 16)))
    train(model, out, a.steps, a.checkpoint_every)


if __name__ == "__main__":
    main()
