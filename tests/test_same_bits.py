"""Same bits as before the refactors: a recorded batch of trials, trials
that reach success (and freeze), the single-robot tests with the hand, a
Fig. 2a grid, and a short GA and ES evolution, against references stored in
tests/data/same-bits.npz (written by the code of 0.8.26, before the env step
was shared with the brax environment).

Float results are the CPU model's and the device count's (XLA rounds per
instruction set): compared bit for bit where both match the references'
machine, else skipped. ``python -m tests.test_same_bits`` rewrites the file
(only when a change is meant to alter results; say so in CHANGELOG.md)."""

from __future__ import annotations

import json
import os
import sys

import jax
import numpy as np
import pytest

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "same-bits.npz")
PAPER = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "jaxtransport", "data", "paper.json")


def outputs(tmp: str) -> dict:
    from jaxtransport import policies, scenarios
    from jaxtransport.analysis import behaviour
    from jaxtransport.analysis.grid import evaluate_grid
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.evolution.engine import EvoConfig
    from jaxtransport.io.driver import evolve
    from jaxtransport.io.rundir import load_stats
    from jaxtransport.rollout import run_batch

    out = {}
    g = np.asarray(json.load(open(PAPER))["genotype"], np.float32)
    sim, p = SimConfig(n_robots=4), default_params()
    keys = jax.random.split(jax.random.key(3), 4)
    bodies = jax.vmap(lambda k: scenarios.evolution_start(k, p, sim))(keys)
    final, tr = run_batch(keys, bodies, g, p, sim, policies.CTRNN, 40, record=True)
    for path, v in jax.tree_util.tree_leaves_with_path((final, tr)):
        out["batch" + jax.tree_util.keystr(path)] = np.asarray(v)
    # trials that reach success and are frozen from then on
    final, tr = run_batch(keys, bodies, g, default_params(success_distance=0.03), sim, policies.CTRNN, 400,
                          record="events")
    out["success_steps"], out["success_done"] = np.asarray(final.steps), np.asarray(final.done)
    out["success_obj"] = np.asarray(tr.obj_pos)
    for name, d in behaviour.single_robot_tests(g, trials=1, steps=80).items():
        for k, v in d.items():
            out[f"behaviour.{name}.{k}"] = np.asarray(v)
    grid = evaluate_grid(g, groups=(3,), trials=2, steps=60)
    out["grid"] = np.asarray([[c.successes, c.mean_displacement] for c in grid], np.float64)
    for alg in ("ga", "openai-es"):
        d = os.path.join(tmp, alg)
        evolve(d, EvoConfig(runs=1, generations=2, population=10, trials=2, steps=20, n_elite=1, n_parents=6,
                            algorithm=alg), progress=False, log=lambda m: None)
        out["evo." + alg] = load_stats(d, components=True)
    return out


def machine() -> dict:
    from jaxtransport.parallel import cpu_model

    return {"cpu": cpu_model(), "devices": len(jax.devices()), "jax": jax.__version__}


@pytest.mark.slow
def test_results_are_the_same_bits_as_the_references(tmp_path):
    ref = np.load(DATA)
    meta = json.loads(str(ref["meta"]))
    if meta != machine():
        pytest.skip(f"references from {meta}, this machine is {machine()}: other float rounding")
    got = outputs(str(tmp_path))
    assert set(got) == set(ref.files) - {"meta"}
    differ = [k for k in got if not np.array_equal(got[k], ref[k], equal_nan=True)]
    assert not differ, f"not the same bits: {differ}"
    assert ref["success_done"].any() and not ref["success_done"].all()  # the references cover both cases


if __name__ == "__main__":
    import tempfile

    import jaxtransport

    jaxtransport.configure_cpu()
    with tempfile.TemporaryDirectory() as tmp:
        arrays = outputs(tmp)
    np.savez_compressed(DATA, meta=json.dumps(machine()), **arrays)
    print(f"wrote {DATA} ({len(arrays)} arrays, {machine()})", file=sys.stderr)
