"""Start poses and the refusal of impossible scenes."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import scenarios
from jaxtransport.config import ConfigError, SimConfig, default_params
from jaxtransport.world.geometry import wrap_angle

P = default_params()


@pytest.mark.parametrize("n", [1, 4, 16])
def test_evolution_start_arcs_and_headings(n):
    cfg = SimConfig(n_robots=n)
    keys = jax.random.split(jax.random.key(0), 50)
    b = jax.vmap(lambda k: scenarios.evolution_start(k, P, cfg))(keys)
    pos = np.asarray(b.robot_pos)
    np.testing.assert_allclose(np.linalg.norm(pos, axis=-1), 0.5, atol=1e-5)
    ang = np.mod(np.arctan2(pos[..., 1], pos[..., 0]), 2 * np.pi)
    arc = np.floor(ang / (2 * np.pi / n)).astype(int)
    assert np.all(arc == np.arange(n))  # one robot per arc
    facing = np.arctan2(-pos[..., 1], -pos[..., 0])
    off = np.asarray(wrap_angle(jnp.asarray(np.asarray(b.robot_theta) - facing)))
    assert np.all(np.abs(off) <= math.radians(60) + 1e-5)
    for i in range(5):
        scenarios.validate_scene(jax.tree_util.tree_map(lambda x: x[i], b), P, cfg)


def test_64_robots_stand_on_a_wider_circle():
    """More than 40 robots do not fit one per arc on 0.5 m: 64 stand on the
    least circle that holds them, r * 1.05 / sin(pi / 64) = 0.792 m, apart."""
    cfg = SimConfig(n_robots=64)
    assert float(scenarios.start_radius(64, 0.037)) == pytest.approx(0.037 * 1.05 / math.sin(math.pi / 64), rel=1e-6)
    assert float(scenarios.start_radius(40, 0.037)) == 0.5  # 40 still fit on the paper's circle
    b = scenarios.evolution_start(jax.random.key(3), P, cfg)
    np.testing.assert_allclose(np.linalg.norm(np.asarray(b.robot_pos), axis=-1), 0.792, atol=1e-3)
    scenarios.validate_scene(b, P, cfg)


@pytest.mark.parametrize("side", ["long", "short"])
def test_side_rows_of_eight(side):
    """A side holds rows of at most ROW_MAX = 8 robots, each further row
    ``spacing`` (0.12 m) behind the last: 16 robots are one row of 8 a side,
    0.12 m apart, 0.5 m out (the placement of 0.10); 64 are four rows a side,
    0.5, 0.62, 0.74 and 0.86 m out, inside the 2.2 m arena."""
    axis = 1 if side == "long" else 0
    for n, rows in ((16, [0.5]), (64, [0.5, 0.62, 0.74, 0.86])):
        cfg = SimConfig(n_robots=n, walls=True)
        b = scenarios.side_start(jax.random.key(1), P, cfg, side, jitter=0.0, heading_jitter=0.0)
        pos = np.asarray(b.robot_pos)
        out, along = np.abs(pos[:, axis]), pos[:, 1 - axis]
        np.testing.assert_allclose(np.unique(np.round(out, 4)), rows, atol=1e-5)
        for d in rows:
            row = np.sort(along[np.isclose(out, d) & (pos[:, axis] < 0)])
            assert len(row) == 8
            np.testing.assert_allclose(row, (np.arange(8) - 3.5) * 0.12, atol=1e-5)
        scenarios.validate_scene(scenarios.side_start(jax.random.key(1), P, cfg, side), P, cfg)


@pytest.mark.parametrize("side", ["long", "short"])
def test_side_start_half_on_each_side(side):
    cfg = SimConfig(n_robots=6, walls=True)
    b = scenarios.side_start(jax.random.key(1), P, cfg, side)
    pos = np.asarray(b.robot_pos)
    axis = 1 if side == "long" else 0
    assert np.sum(pos[:, axis] < 0) == 3 and np.sum(pos[:, axis] > 0) == 3
    np.testing.assert_allclose(np.abs(pos[:, axis]), 0.5, atol=0.021)
    scenarios.validate_scene(b, P, cfg)


def test_single_start():
    cfg = SimConfig(n_robots=1)
    b = scenarios.single_start(P, cfg)
    np.testing.assert_allclose(np.asarray(b.robot_pos), [[0.0, -0.23]], atol=1e-6)
    assert float(b.robot_theta[0]) == pytest.approx(math.pi / 2)


def test_impossible_scenes_are_refused():
    cfg = SimConfig(n_robots=2)
    with pytest.raises(ConfigError, match="overlaps the object"):
        scenarios.explicit_start([[0.0, -0.05], [0.5, 0.5]], [0.0, 0.0], P, cfg)
    with pytest.raises(ConfigError, match="robots 0 and 1 overlap"):
        scenarios.explicit_start([[0.5, 0.5], [0.55, 0.5]], [0.0, 0.0], P, cfg)
    with pytest.raises(ConfigError, match="shape"):
        scenarios.explicit_start([[0.5, 0.5]], [0.0], P, cfg)
    walled = SimConfig(n_robots=1, walls=True)
    with pytest.raises(ConfigError, match="outside"):
        scenarios.explicit_start([[1.09, 0.0]], [0.0], P, walled)
    with pytest.raises(ConfigError, match="obj_mass"):
        default_params(obj_mass=-1.0)
    with pytest.raises(ConfigError, match="obj_length"):
        default_params(obj_length=0.0)
    with pytest.raises(ConfigError, match="unknown parameter"):
        default_params(mass=1.0)
    with pytest.raises(ConfigError, match="n_robots"):
        SimConfig(n_robots=0).validate()
