"""Rollouts: determinism, jit vs eager, termination, padding."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import ctrnn, policies, rollout, scenarios
from jaxtransport.config import SimConfig, default_params

CFG = SimConfig(n_robots=4)
P = default_params()


def _batch(n, seed=0, cfg=CFG, p=P):
    keys = jax.random.split(jax.random.key(seed), n)
    return keys, jax.vmap(lambda k: scenarios.evolution_start(k, p, cfg))(keys)


def test_same_key_same_bits_and_different_key_differs():
    keys, b = _batch(8)
    g = jax.random.uniform(jax.random.key(5), (ctrnn.N_GENES,))
    a, _ = rollout.run_batch(keys, b, g, P, CFG, policies.CTRNN, 40)
    c, _ = rollout.run_batch(keys, b, g, P, CFG, policies.CTRNN, 40)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(c)):
        assert np.array_equal(np.asarray(x), np.asarray(y))
    keys2 = jax.random.split(jax.random.key(9), 8)
    d, _ = rollout.run_batch(keys2, b, g, P, CFG, policies.CTRNN, 40)
    assert not np.array_equal(np.asarray(a.bodies.robot_pos), np.asarray(d.bodies.robot_pos))


@pytest.mark.slow
def test_a_trial_does_not_depend_on_its_batch():
    """The same 4 trials alone and inside a larger batch agree to float32
    rounding (different batch sizes are different compiled programs, so
    bit-equality is not promised across them; the noise is the same bits)."""
    keys, b = _batch(4)
    g = jax.random.uniform(jax.random.key(5), (ctrnn.N_GENES,))
    a, _ = rollout.run_batch(keys, b, g, P, CFG, policies.CTRNN, 30)
    keys8 = jnp.concatenate([keys, jax.random.split(jax.random.key(1), 60)])
    b8 = jax.tree_util.tree_map(lambda x: jnp.concatenate([x, jnp.repeat(x[:1], 60, 0)]), b)
    c, _ = rollout.run_batch(keys8, b8, g, P, CFG, policies.CTRNN, 30)
    np.testing.assert_allclose(np.asarray(a.bodies.robot_pos), np.asarray(c.bodies.robot_pos[:4]), atol=2e-5)
    one, _ = rollout.run_batch(keys[2:3], jax.tree_util.tree_map(lambda x: x[2:3], b), g, P, CFG, policies.CTRNN, 30)
    np.testing.assert_allclose(np.asarray(one.bodies.robot_pos[0]), np.asarray(a.bodies.robot_pos[2]), atol=2e-5)


def test_termination_freezes_the_trial():
    cfg = SimConfig(n_robots=1)
    p = default_params(obj_mass=0.15, success_distance=0.05, motor_noise=0.0)
    b = scenarios.face_start(p, cfg, [0.0])
    keys = jax.random.split(jax.random.key(0), 1)
    b1 = jax.tree_util.tree_map(lambda x: x[None], b)
    final, tr = rollout.run_batch(keys, b1, jnp.ones(2), p, cfg, policies.CONSTANT, 200, record=True)
    done = np.asarray(tr.done[0])
    first = int(np.argmax(done))
    assert 0 < first < 150 and done[first:].all()
    assert int(final.steps[0]) == first + 1
    pos = np.asarray(tr.obj_pos[0])
    assert np.all(pos[first:] == pos[first])  # frozen
    assert np.linalg.norm(pos[first]) >= 0.05


def test_jit_equals_eager_rollout():
    cfg = SimConfig(n_robots=2, substeps=1, iterations=1, friction_nx=2, friction_ny=1, unroll=True)
    p = default_params()
    b = scenarios.make_bodies([[0.0, -0.12], [0.3, 0.0]], [math.pi / 2, math.pi], jnp.zeros(2), 0.0, cfg)
    g = jax.random.uniform(jax.random.key(2), (ctrnn.N_GENES,))
    key = jax.random.key(3)
    jitted = jax.jit(rollout.run_trial, static_argnums=(4, 5, 6))(key, b, g, p, cfg, policies.CTRNN, 3)
    with jax.disable_jit():
        eager = rollout.run_trial(key, b, g, p, cfg, policies.CTRNN, 3)
    for x, y in zip(jax.tree_util.tree_leaves(jitted[0]), jax.tree_util.tree_leaves(eager[0])):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-6)


def test_trace_shapes():
    keys, b = _batch(2)
    g = jax.random.uniform(jax.random.key(5), (ctrnn.N_GENES,))
    _, tr = rollout.run_batch(keys, b, g, P, CFG, policies.CTRNN, 12, record=True)
    assert tr.inputs.shape == (2, 12, 4, 15)
    assert tr.wheels.shape == (2, 12, 4, 2)
    assert tr.touch_robot.shape == (2, 12, 4, 4)
    assert tr.robot_pos.shape == (2, 12, 4, 2)


def test_trace_bytes_matches_the_recorded_trace(monkeypatch):
    """The chunk planner's per-trial trace size equals what run_batch records
    (the programs of test_trace_shapes, so nothing new compiles), and an
    answer kept from before equals a fresh one for each group size and mode."""
    keys, b = _batch(2)
    g = jax.random.uniform(jax.random.key(5), (ctrnn.N_GENES,))
    for record in (True, "events"):
        want = rollout.trace_bytes(keys, b, g, P, CFG, policies.CTRNN, 12, record)
        _, tr = rollout.run_batch(keys, b, g, P, CFG, policies.CTRNN, 12, record=record)
        assert want == sum(x.size * x.dtype.itemsize for x in jax.tree_util.tree_leaves(tr)) // 2, record
    kept = {}
    for n in (2, 4, 2):
        cfg = SimConfig(n_robots=n)
        k, bn = _batch(3, cfg=cfg)
        for record in ("events", True):
            kept.setdefault((n, record), rollout.trace_bytes(k, bn, g, P, cfg, policies.CTRNN, 7, record))
            assert rollout.trace_bytes(k, bn, g, P, cfg, policies.CTRNN, 7, record) == kept[(n, record)]
    monkeypatch.setattr(rollout, "_TRACE_BYTES", {})  # fresh answers
    for (n, record), v in kept.items():
        cfg = SimConfig(n_robots=n)
        k, bn = _batch(3, cfg=cfg)
        assert rollout.trace_bytes(k, bn, g, P, cfg, policies.CTRNN, 7, record) == v
    assert kept[(4, True)] > kept[(2, True)] > kept[(2, "events")]
    assert rollout.trace_bytes(k, bn, g, P, cfg, policies.CTRNN, 14, True) > kept[(2, True)]  # steps are in the key
    assert rollout.trace_bytes(k, bn, g, P, cfg, policies.CTRNN, 7, False) == 0


def test_params_vmapped_over_trials():
    """Object mass is a traced parameter: one batch, light and heavy objects."""
    cfg = SimConfig(n_robots=1)
    base = default_params(motor_noise=0.0, success_distance=100.0)
    from jaxtransport.config import SimParams

    masses = jnp.array([0.15, 0.6])
    params = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), base)
    params = params.replace(obj_mass=masses)
    assert isinstance(params, SimParams)
    b = scenarios.face_start(base, cfg, [0.0])
    b2 = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), b)
    keys = jax.random.split(jax.random.key(0), 2)
    final, _ = rollout.run_batch(keys, b2, jnp.ones(2), params, cfg, policies.CONSTANT, 100, params_batched=True)
    d = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
    assert d[0] > 0.3 and d[1] < 0.01
