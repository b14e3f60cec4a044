"""Batches split across devices: the XLA option configure_cpu sets, the split
itself, and the solver-loop choice that depends on the per-device batch."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import parallel, policies, scenarios
from jaxtransport.config import SimConfig, default_params
from jaxtransport.evolution import engine as E
from jaxtransport.rollout import run_batch


def test_resolve_unroll_by_trials_per_device(monkeypatch):
    cfg = SimConfig()
    assert cfg.unroll is None
    monkeypatch.setattr(parallel, "n_devices", lambda: 2)
    assert parallel.resolve_unroll(cfg, 2 * parallel.UNROLL_MIN_TRIALS).unroll is True
    assert parallel.resolve_unroll(cfg, 2 * parallel.UNROLL_MIN_TRIALS - 2).unroll is False
    # an odd batch is not split: all of it runs on one device
    assert parallel.resolve_unroll(cfg, parallel.UNROLL_MIN_TRIALS + 1).unroll is True
    assert parallel.trials_per_device(4097) == 4097 and parallel.trials_per_device(4096) == 2048
    # an explicit choice is kept
    assert parallel.resolve_unroll(cfg.replace(unroll=False), 10**6).unroll is False
    assert parallel.resolve_unroll(cfg.replace(unroll=True), 2).unroll is True
    with pytest.raises(ValueError, match="unroll"):
        SimConfig(unroll="yes").validate()

@pytest.mark.skipif(len(jax.devices()) < 2, reason="needs two devices (two CPU cores)")
def test_split_batch_gives_the_same_trials():
    """Robots driving freely (no contacts: nothing chaotic) give the same
    final poses whether the batch runs on one device or across all."""
    p = default_params()
    cfg = SimConfig(n_robots=2)
    n = 2 * len(jax.devices())
    keys = jax.random.split(jax.random.key(3), n)
    far = [scenarios.explicit_start([[2.0 + 0.01 * i, 0.0], [-2.0, 0.1 * i]], [0.3 * i, -0.2 * i], p, cfg)
           for i in range(n)]
    bodies = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *far)
    cmd = jnp.array([0.7, 0.4])
    split = parallel.shard(bodies)
    assert len(jax.tree_util.tree_leaves(split)[0].sharding.device_set) == len(jax.devices())
    a, _ = run_batch(keys, bodies, cmd, p, cfg, policies.CONSTANT, 40)  # split inside run_batch
    assert len(a.bodies.robot_pos.sharding.device_set) == len(jax.devices())
    one = jax.devices()[0]
    b, _ = run_batch(keys[:1], jax.tree_util.tree_map(lambda x: x[:1], bodies), cmd, p, cfg, policies.CONSTANT, 40)
    np.testing.assert_allclose(np.asarray(a.bodies.robot_pos[:1]), np.asarray(b.bodies.robot_pos), atol=1e-5)
    assert one in b.bodies.robot_pos.sharding.device_set
    # the same call twice: the same bits
    c, _ = run_batch(keys, bodies, cmd, p, cfg, policies.CONSTANT, 40)
    assert np.array_equal(np.asarray(a.bodies.robot_pos), np.asarray(c.bodies.robot_pos))

@pytest.mark.skipif(len(jax.devices()) < 2, reason="needs two devices (two CPU cores)")
def test_one_run_splits_its_population():
    pops = jnp.zeros((1, 8, 165))
    placed = E.shard_population(pops)
    spec = placed.sharding.spec
    assert tuple(spec)[:2] == (None, "batch")
    runs = E.shard_population(jnp.zeros((2 * len(jax.devices()), 8, 165)))
    assert tuple(runs.sharding.spec)[0] == "batch"
    odd = E.shard_population(jnp.zeros((1, 7, 165))) if len(jax.devices()) == 2 else pops
    assert len(odd.sharding.device_set) == 1

def test_chunk_count_divides_the_population(monkeypatch):
    monkeypatch.setattr(parallel, "n_devices", lambda: 2)
    monkeypatch.setattr(parallel, "CHUNK_TRIALS", 3000)
    assert parallel.chunks(100, 20) == 1  # one run, 20 trials: 1,000 per device
    assert parallel.chunks(100, 12 * 20) == 4  # the paper's generation: 4 x 3,000 per device
    assert parallel.chunks(100, 12 * 30) == 10  # 18,000 per device: 6 chunks needed, 10 divides 100
    assert parallel.chunks(7, 12 * 1000) == 7  # a prime population: one genotype per chunk
    assert parallel.chunks(100, 12 * 20, robots=16) == 20  # 16 robots: chunks of at most 750 per device

@pytest.mark.slow
def test_chunked_population_gives_the_same_trials(monkeypatch):
    """Genotypes run chunk by chunk (interleaved) give the same final states,
    in the same order, as one batch (free driving: nothing chaotic)."""
    from jaxtransport import rollout

    p = default_params()
    cfg = SimConfig(n_robots=2)
    keys = jax.random.split(jax.random.key(5), 3)
    far = [scenarios.explicit_start([[2.0, 0.1 * i], [-2.0, 0.0]], [0.2 * i, 1.0], p, cfg) for i in range(3)]
    bodies = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *far)
    cmds = jnp.stack([jnp.array([0.2 + 0.1 * g, 0.9 - 0.1 * g]) for g in range(6)])  # (G=6, 2) constant commands
    whole = rollout.run_population(keys, bodies, cmds, p, cfg, policies.CONSTANT, 30)
    monkeypatch.setattr(parallel, "CHUNK_TRIALS", 3)
    assert parallel.chunks(6, 3) > 1
    chunked = rollout.run_population(keys, bodies, cmds, p, cfg, policies.CONSTANT, 30)
    assert chunked.bodies.robot_pos.shape == whole.bodies.robot_pos.shape == (6, 3, 2, 2)
    np.testing.assert_allclose(np.asarray(chunked.bodies.robot_pos), np.asarray(whole.bodies.robot_pos), atol=1e-5)
    # genotype g really drove with its own command: different paths per genotype
    assert np.abs(np.diff(np.asarray(whole.bodies.robot_pos[:, 0, 0, 1]))).min() > 1e-3
