"""world/bodies.py: per-trial Bodies and the batch-minor World, and the
solver's warm-start impulses."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.config import SimConfig
from jaxtransport.world.bodies import from_world, impulse_shapes, make_bodies, to_world


def test_make_bodies_at_rest():
    b = make_bodies([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]], [0.0, 1.0, 2.0], (1.0, 2.0), 0.5, SimConfig(n_robots=3))
    assert b.robot_pos.shape == (3, 2) and b.robot_pos.dtype == jnp.float32
    assert float(jnp.abs(b.robot_vel).max()) == 0.0 and float(b.obj_omega) == 0.0
    np.testing.assert_allclose(b.obj_pos, [1.0, 2.0])


def test_world_round_trip_moves_the_trial_axis_last():
    cfg = SimConfig(n_robots=3, walls=True)
    keys = jax.random.split(jax.random.key(0), 5)
    bs = jax.vmap(lambda k: make_bodies(jax.random.normal(k, (3, 2)), jax.random.normal(k, (3,)),
                                        jnp.ones(2), 0.3, cfg))(keys)
    w = to_world(bs, cfg)
    assert w.rx.shape == (3, 5) and w.ox.shape == (5,)
    assert set(w.impulses) == set(impulse_shapes(cfg)) and w.impulses["rr_n"].shape == (3, 3, 5)
    back = from_world(w)
    for a, b in zip(jax.tree_util.tree_leaves(back), jax.tree_util.tree_leaves(bs)):
        np.testing.assert_array_equal(a, b)


def test_impulse_shapes_follow_the_scene():
    one = impulse_shapes(SimConfig(n_robots=1))
    assert "rr_n" not in one and "rw_n" not in one and one["g"] == (3,)
    walled = impulse_shapes(SimConfig(n_robots=4, walls=True))
    assert walled["rw_n"] == (4, 4) and walled["ow_n"] == (4, 4) and walled["rr_t"] == (4, 4)
    points = impulse_shapes(SimConfig(n_robots=2, ground="points", friction_nx=8, friction_ny=2))
    assert points["gx"] == (16,) and "g" not in points
