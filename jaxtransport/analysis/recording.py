"""One trial recorded step by step, for drawing (``jaxtransport render``) or
analysis: the Fig. 2a protocol (walled 2.2 m arena, success at 1 m) unless
told otherwise."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import policies, scenarios
from jaxtransport.analysis.grid import FIG2A_STEPS, SUCCESS_DISTANCE, check_world
from jaxtransport.config import MAX_ROBOTS, ConfigError, SimConfig, default_params
from jaxtransport.rollout import run_batch
from jaxtransport.world import shapes


@dataclasses.dataclass(frozen=True)
class RenderConfig:
    n_robots: int = 4
    length: float = 0.30  # m
    mass: float | None = None  # kg; default 150 g per robot
    side: str = "long"  # start: long, short, or evolution (the circle)
    seed: int = 0
    steps: int = FIG2A_STEPS
    robot: int = 0  # whose sensors are plotted
    walls: bool = True
    #: the object's shape spec (``--object``; :func:`jaxtransport.world.shapes.parse`); None: the cuboid
    #: ``length`` x 6 cm
    object: str | None = None

    @property
    def shape(self):
        """The object's :class:`~jaxtransport.world.shapes.Shape` (None: the cuboid)."""
        from jaxtransport.world import shapes

        return shapes.from_spec(self.object)

    def validate(self) -> RenderConfig:
        if not 1 <= self.n_robots <= MAX_ROBOTS:
            raise ConfigError(f"--groups must be in 1..{MAX_ROBOTS}, got {self.n_robots}")
        if self.side not in ("long", "short", "evolution"):
            raise ConfigError(f"--side must be long, short or evolution, got {self.side!r}")
        if not 0 <= self.robot < self.n_robots:
            raise ConfigError(f"--robot must be in 0..{self.n_robots - 1}, got {self.robot}")
        if self.steps < 1:
            raise ConfigError("--steps must be >= 1")
        _ = self.shape  # a bad shape: ConfigError
        return self

    @property
    def obj_mass(self) -> float:
        return self.mass if self.mass is not None else 0.150 * self.n_robots


def record_trial(genotype, rc: RenderConfig, sim: SimConfig | None = None, policy=policies.CTRNN, mask=None,
                 world: dict | None = None):
    """Run one trial with the full trace. Returns ``(params, final, trace)``
    with the batch axis removed. ``world`` overrides SimParams fields as in
    :func:`jaxtransport.analysis.grid.evaluate_grid`."""
    rc.validate()
    theta = jnp.asarray(policies.check_theta(policy, genotype))
    shape = rc.shape
    cfg = (sim or SimConfig()).replace(n_robots=rc.n_robots, walls=rc.walls, shape=shape)
    size = dict(obj_length=rc.length) if shape is None else dict(zip(("obj_length", "obj_width"), shapes.size(shape)))
    p = default_params(**size, obj_mass=rc.obj_mass, success_distance=SUCCESS_DISTANCE, **check_world(world))
    k_trial, k_pose = jax.random.split(jax.random.key(rc.seed))
    if rc.side == "evolution":
        b = scenarios.evolution_start(k_pose, p, cfg)
    else:
        b = scenarios.side_start(k_pose, p, cfg, rc.side)
    scenarios.validate_scene(b, p, cfg)
    one = lambda x: x[None]  # noqa: E731
    final, trace = run_batch(k_trial[None], jax.tree_util.tree_map(one, b), theta, p, cfg, policy, rc.steps,
                             record=True, mask=mask)
    first = lambda x: np.asarray(x[0])  # noqa: E731
    return p, jax.tree_util.tree_map(first, final), jax.tree_util.tree_map(first, trace)
