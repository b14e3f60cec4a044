"""Train a controller for the transport task with brax's trainers.

The environment is ``jaxtransport.envs.TransportEnv`` (brax name
``"jaxtransport"``); by default the policy is one MLP shared by every robot
(homogeneous control, as in the paper; ``--centralised`` uses brax's own
network over the whole group). Needs the brax extra:
``pip install -e ".[brax]"``.

    python scripts/train_brax.py --trainer es --timesteps 2000000
    python scripts/train_brax.py --trainer es --timesteps 200000    # about 1 min on 2 CPU cores
    python scripts/train_brax.py --trainer ppo --robots 4 --episode-steps 300

Writes OUT/config.json, OUT/progress.csv (env steps, evaluation return),
OUT/progress.png and OUT/params.pkl (``brax.io.model.load_params``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--trainer", choices=["es", "ppo"], default="es")
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--episode-steps", type=int, default=300, help="control steps per episode (0.13 s each)")
    p.add_argument("--timesteps", type=int, default=200_000, help="environment steps to train for")
    p.add_argument("--evals", type=int, default=5, help="evaluations during training")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--centralised", action="store_true", help="brax's network over the whole group")
    p.add_argument("--out", default=None, help="output directory (default runs/brax-TRAINER-sSEED)")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line (last line)")
    a = p.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.config import ConfigError
    from jaxtransport.files import fresh_dir, prepare_out, write_csv, write_json

    try:
        import brax  # noqa: F401
    except ImportError:
        print('train_brax: error: brax is not installed; pip install -e ".[brax]"', file=sys.stderr)
        return 2
    try:
        if a.robots < 1 or a.episode_steps < 1 or a.timesteps < 1 or a.evals < 1:
            raise ConfigError("--robots, --episode-steps, --timesteps and --evals must be >= 1")
        from jaxtransport.envs import TransportEnv, make_es_networks, make_ppo_networks

        env = TransportEnv(n_robots=a.robots, episode_steps=a.episode_steps)
        out = a.out or fresh_dir(os.path.join("runs", f"brax-{a.trainer}-s{a.seed}"), "config.json")
        prepare_out(out, "config.json", a.overwrite)
    except ConfigError as e:
        print(f"train_brax: error: {e}", file=sys.stderr)
        return 2

    with contextlib.redirect_stdout(sys.stderr):  # brax may print import notices
        from brax.io import model
        from brax.training.agents.es import train as es_train
        from brax.training.agents.ppo import train as ppo_train

    rows, t0 = [], time.time()

    def progress(step, metrics):
        rows.append([int(step), float(metrics["eval/episode_reward"]), round(time.time() - t0, 2)])
        if not a.json:
            print(f"  {int(step):>10,} env-steps  eval return {rows[-1][1]:8.3f}  ({rows[-1][2]:.0f} s)")

    common = dict(num_timesteps=a.timesteps, episode_length=a.episode_steps, num_evals=a.evals, seed=a.seed,
                  progress_fn=progress)
    if a.trainer == "es":
        kw = dict(population_size=32, num_eval_envs=16, learning_rate=0.01, perturbation_std=0.05)
        if not a.centralised:
            kw["network_factory"] = make_es_networks
        make_policy, params, _ = es_train.train(env, **common, **kw)
    else:
        kw = dict(num_envs=32, batch_size=32, num_minibatches=4, unroll_length=20, num_updates_per_batch=2,
                  num_eval_envs=16, learning_rate=3e-4, entropy_cost=1e-3, discounting=0.99)
        if not a.centralised:
            kw["network_factory"] = make_ppo_networks
        make_policy, params, _ = ppo_train.train(env, **common, **kw)
    wall = time.time() - t0

    config = {"trainer": a.trainer, "robots": a.robots, "episode_steps": a.episode_steps, "timesteps": a.timesteps,
              "seed": a.seed, "network": "centralised" if a.centralised else "shared per robot", **kw}
    config.pop("network_factory", None)
    write_json(os.path.join(out, "config.json"), config)
    write_csv(os.path.join(out, "progress.csv"), ["env_steps", "eval_return", "seconds"], rows)
    model.save_params(os.path.join(out, "params.pkl"), params)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot([r[0] for r in rows], [r[1] for r in rows], "o-")
    ax.set_xlabel("env-steps")
    ax.set_ylabel("evaluation return (F_e - f1(0))")
    ax.set_title(f"brax {a.trainer.upper()}, {a.robots} robots, {config['network']}")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "progress.png"), dpi=120)
    plt.close(fig)
    summary = {"out": out, "final_eval_return": rows[-1][1] if rows else None, "wall_seconds": round(wall, 1),
               **config}
    if a.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {out}/: config.json progress.csv progress.png params.pkl ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
