"""A hand-written controller, plugged into the same simulator, evaluated on
the Fig. 2a grid beside the packaged champion.

Shows the :class:`jaxtransport.policies.Policy` interface: four pure functions
over batch-minor arrays (inputs (15, N, *B) -> wheels (2, N, *B)), with a
per-robot state. The controller is a scripted version of the paper's
proximate mechanism: steer towards the object seen by the camera, push while
the front IR sensors touch it, and when the optic flow says the robot is not
moving although it pushes, back off and turn for a while (repositioning),
then try again. Its three parameters (the theta pytree, traced) are the flow
level under which the robot counts as stuck, the steps it tolerates being
stuck, and the steps it spends repositioning.

It does not transport the object: robots that re-approach steer to the
nearest face again, so the group never settles on one side (measured with
the default theta on 4 robots, 6 trials per condition: 0 successes, mean
displacement 3-10 cm in 180 s, where the evolved champion succeeds in most
trials). Agreeing on a direction from self-motion feedback alone is what
evolution finds and a first hand design misses: a template to start from,
not a baseline to beat.

The same controller is also evolvable: :data:`EVOLVABLE` maps three genes in
[0, 1] to its theta (flow level 0-0.2, patience 1-60 steps, repositioning
2-80 steps), and ``--evolve G`` evolves it with the paper's GA (or
``--algorithm openai-es``) for G generations through the library API
(``EvoConfig(controller="custom_controller:EVOLVABLE")``: any importable
``module:ATTRIBUTE`` naming a Policy with ``n_genes``), then evaluates the
evolved theta beside the hand-set one.

    python scripts/custom_controller.py --groups 3,4 --trials 10 --out custom    # about 30 s on 2 CPU cores
    python scripts/custom_controller.py --evolve 10 --groups 4 --trials 10 --out evolved   # about 3 min
"""

from __future__ import annotations

import argparse
import os
import sys

import jax.numpy as jnp
import numpy as np

from jaxtransport.cli.args import int_list


def _prepare(theta, batched):
    """theta (3,) -> (3, 1, 1), broadcasting against (N, *B); batched (T, 3) -> (3, 1, T)."""
    th = jnp.asarray(theta, jnp.float32)
    return th.T[:, None, :] if batched else th[:, None, None]


def _init(th, n_robots, batch_shape):
    """Per robot: steps stuck so far, steps of repositioning left."""
    z = jnp.zeros((n_robots,) + tuple(batch_shape), jnp.float32)
    return z, z


def _act(th, state, x, rand, dt):
    del rand, dt
    stuck_flow, patience, backoff = th[0], th[1], th[2]
    stuck, left = state
    front = jnp.maximum(x[0], x[7])  # ir1, ir8: +-17 deg
    cam_l, cam_c, cam_r = x[8], x[9], x[10]
    forward = x[11]  # optic flow +x (forward displacement, 1 = full speed)
    seen = jnp.maximum(jnp.maximum(cam_l, cam_c), cam_r) > 0.1  # above the camera noise
    # steer to the object (or search by turning on the spot), full speed once in contact
    turn = jnp.where(seen, 0.6 * (cam_r - cam_l), 0.5)
    base = jnp.where(seen, jnp.where(front > 0.3, 1.0, 0.8), 0.0)
    pushing = front > 0.3
    stuck = jnp.where(pushing & (forward < stuck_flow), stuck + 1, 0.0)
    left = jnp.where((left <= 0) & (stuck > patience), backoff, jnp.maximum(left - 1, 0.0))
    reposition = left > 0
    wl = jnp.where(reposition, jnp.where(left > backoff / 2, -0.6, 0.8), base + turn)
    wr = jnp.where(reposition, jnp.where(left > backoff / 2, -0.2, -0.2), base - turn)
    stuck = jnp.where(reposition, 0.0, stuck)
    return (stuck, left), jnp.clip(jnp.stack([wl, wr]), -1.0, 1.0)


def make_policy():
    from jaxtransport.policies import Policy

    return Policy("persistent-pusher", _prepare, _init, _act)


#: the genes' ranges: flow level, patience (steps), repositioning (steps)
GENE_RANGES = ((0.0, 0.2), (1.0, 60.0), (2.0, 80.0))


def theta_of(genes):
    """The theta (3,) of genes in [0, 1] (or (T, 3) of (T, 3))."""
    lo = jnp.array([r[0] for r in GENE_RANGES], jnp.float32)
    hi = jnp.array([r[1] for r in GENE_RANGES], jnp.float32)
    return lo + (hi - lo) * jnp.asarray(genes, jnp.float32)


def _prepare_genes(genes, batched):
    return _prepare(theta_of(genes), batched)


def _evolvable():
    from jaxtransport.policies import Policy

    return Policy("persistent-pusher-genes", _prepare_genes, _init, _act, n_genes=3)


#: the controller as evolution sees it: 3 genes (``--controller custom_controller:EVOLVABLE``)
EVOLVABLE = _evolvable()


#: stuck below 5 % of full speed forward for 20 steps (2.6 s), then 40 steps
#: (5.2 s) of repositioning: the best of a few settings tried on 4 robots
DEFAULT_THETA = (0.05, 20.0, 40.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes, e.g. 3,4 or 3-6 (default 3-6)")
    ap.add_argument("--trials", type=int, default=10, help="trials per condition (default 10)")
    ap.add_argument("--steps", type=int, default=None, help="control steps per trial (default: Fig. 2a's 1384)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--theta", default=",".join(str(x) for x in DEFAULT_THETA),
                    help="stuck flow level, patience (steps), repositioning (steps)")
    ap.add_argument("--out", default=None, help="write custom_controller.csv and .json here")
    ap.add_argument("--overwrite", action="store_true", help="replace a result already in --out")
    ap.add_argument("--evolve", type=int, default=0, metavar="G",
                    help="also evolve the controller's 3 genes for G generations (the quick preset's trials) and "
                         "evaluate the evolved theta (needs --out: the run directory is OUT/run)")
    ap.add_argument("--algorithm", default="ga", help="with --evolve: ga (default) or openai-es")
    ap.add_argument("--population", type=int, default=20, help="with --evolve: genotypes per generation (default 20)")
    a = ap.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.analysis.grid import FIG2A_STEPS, evaluate_grid, total
    from jaxtransport.config import ConfigError
    from jaxtransport.files import prepare_out, write_csv, write_json
    from jaxtransport.io.sources import load_genotype

    try:
        groups = a.groups
        theta = tuple(float(t) for t in a.theta.split(","))
        if len(theta) != 3:
            raise ConfigError(f"--theta takes 3 numbers, got {len(theta)}")
        steps = a.steps or FIG2A_STEPS
        if a.out:
            prepare_out(a.out, "custom_controller.json", a.overwrite)
        if a.evolve and not a.out:
            raise ConfigError("--evolve writes a run directory: give --out")
        custom = evaluate_grid(np.asarray(theta, np.float32), groups, a.trials, a.seed, steps, record_events=False,
                               policy=make_policy())
        evolved = _evolve(a, groups, steps) if a.evolve else None
        genotype, desc = load_genotype(None)
        champ = evaluate_grid(genotype, groups, a.trials, a.seed, steps, record_events=False)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{'condition':<28} {'scripted':>9} {'champion':>9}   (success rate, {a.trials} trials each)")
    rows = []
    for c, ch in zip(custom, champ):
        print(f"{c.condition.label:<28} {100 * c.rate:>8.0f}% {100 * ch.rate:>8.0f}%")
        rows.append([c.condition.n_robots, c.condition.length, c.condition.mass, c.successes, ch.successes, c.trials])
    t_c, t_ch = total(custom), total(champ)
    print(f"{'all':<28} {t_c.successes:>5}/{t_c.trials:<3} {t_ch.successes:>5}/{t_ch.trials:<3}   champion: {desc}")
    if evolved is not None:
        genes, results = evolved
        t_e = total(results)
        print(f"evolved theta {[round(float(x), 3) for x in theta_of(genes)]}: {t_e.successes}/{t_e.trials} "
              f"successful trials (hand-set: {t_c.successes}/{t_c.trials})")
    if a.out:
        out = a.out
        write_csv(os.path.join(out, "custom_controller.csv"),
                  ["n_robots", "length", "mass", "scripted_successes", "champion_successes", "trials"], rows)
        write_json(os.path.join(out, "custom_controller.json"),
                   {"theta": list(theta), "groups": list(groups), "trials": a.trials, "seed": a.seed, "steps": steps,
                    "scripted": [r.as_dict() for r in custom], "champion": [r.as_dict() for r in champ],
                    "champion_source": desc,
                    **({"evolved": {"run_dir": os.path.join(out, "run"), "algorithm": a.algorithm,
                                    "genes": [float(x) for x in evolved[0]],
                                    "theta": [float(x) for x in theta_of(evolved[0])],
                                    "results": [r.as_dict() for r in evolved[1]]}} if evolved else {})})
        print(f"wrote {out}")
    return 0



def _evolve(a, groups, steps):
    """Evolve :data:`EVOLVABLE` in OUT/run and evaluate its last best genotype:
    ``(genes (3,), grid results)``."""
    from jaxtransport.analysis.grid import evaluate_grid
    from jaxtransport.evolution.engine import PRESETS
    from jaxtransport.io.driver import evolve
    from jaxtransport.io.sources import load_controller

    here = os.path.dirname(os.path.abspath(__file__))
    if here not in sys.path:  # the controller is named as an importable module:attribute
        sys.path.insert(0, here)
    cfg = PRESETS["quick"].replace(generations=a.evolve, population=a.population, algorithm=a.algorithm,
                                   n_elite=max(1, a.population // 12), n_parents=max(1, 3 * a.population // 5),
                                   controller="custom_controller:EVOLVABLE", seed=a.seed)
    run = os.path.join(a.out, "run")
    evolve(run, cfg.validate(), progress=False, overwrite=a.overwrite, log=lambda m: None)
    genes, _, disabled, world, policy = load_controller(run)
    return genes, evaluate_grid(genes, groups, a.trials, a.seed, steps, record_events=False, policy=policy)


if __name__ == "__main__":
    sys.exit(main())
