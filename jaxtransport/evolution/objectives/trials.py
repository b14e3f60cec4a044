"""Trial sets: which scenes a genotype is scored on in one generation.

A trial set is a small frozen (hashable, static) object with

* ``name``: how config.json and ``--trial-set`` name it;
* ``validate(cfg)``: refuse what it cannot run (ConfigError);
* ``groups(cfg)``: the group sizes of its trials;
* ``components(key, pop, params, cfg) -> (P, E, 3)``: f1, f2, f3 of every
  genotype of ``pop`` on each of the generation's ``cfg.trials`` trials
  (f1 scaled to the reference group ``cfg.n_robots``);
* ``describe(cfg)``: the scene in one line (printed by ``evolve``);
* ``to_json()``: its fields (``name`` first), read back by
  :func:`jaxtransport.evolution.objectives.trial_set_from_json`.

The paper's (:class:`PaperTrials`, MODEL.md section 4) and three named
deviations are here: :class:`Fig2aTrials` (every trial drawn from the Fig. 2a
grid), :class:`MixedTrials` (some of the paper's, the rest from the grid) and
:class:`ShapesTrials` (the paper's trials around objects of several shapes).
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from jaxtransport import scenarios
from jaxtransport.config import MASS_PER_ROBOT, OBJECT_LENGTHS, MAX_ROBOTS, ConfigError, SimParams
from jaxtransport.fitness import fitness_components
from jaxtransport.rollout import run_population

#: The Fig. 2a grid's group sizes (its lengths and masses per robot are
#: ``config.OBJECT_LENGTHS`` and ``config.MASS_PER_ROBOT``).
FIG2A_GROUPS = (3, 4, 5, 6)
#: the largest group a trial set takes
MAX_GROUP = MAX_ROBOTS


def _check_sizes(sizes, what: str) -> None:
    if len(set(sizes)) != len(sizes) or not all(1 <= n <= MAX_GROUP for n in sizes):
        raise ConfigError(f"{what} must be distinct sizes in 1..{MAX_GROUP}, got {list(sizes)}")


def _scaled(comp: jnp.ndarray, n: int, cfg) -> jnp.ndarray:
    """f1 sums over the robots: scaled to the reference group (n_robots) so
    that every trial weighs as one of the paper's."""
    return comp if n == cfg.n_robots else comp * jnp.array([cfg.n_robots / n, 1.0, 1.0])


def paper_components(key: jax.Array, pop: jnp.ndarray, params: SimParams, cfg, count: int,
                     groups: tuple[int, ...]) -> list:
    """``count`` of the paper's trials (``groups`` robots each, split evenly,
    on a circle around the configured object; a group of N gets the same
    load per robot) as a list of (P, E_N, 3) components, one per group."""
    mask = cfg.input_mask()
    comps = []
    for n in groups:
        sim = cfg.sim_config().replace(n_robots=n)
        # n_robots alone keeps the paper's keys; other groups draw theirs per size
        one = groups == (cfg.n_robots,)
        keys = jax.random.split(key if one else jax.random.fold_in(key, n), count // len(groups))
        p = params if n == cfg.n_robots else params.replace(obj_mass=params.obj_mass * (n / cfg.n_robots))
        bodies = jax.vmap(lambda k, p=p, sim=sim: scenarios.evolution_start(k, p, sim))(keys)
        final = run_population(keys, bodies, pop, p, sim, cfg.policy(), cfg.steps, mask, share=cfg.runs)
        comps.append(_scaled(fitness_components(final, cfg.steps), n, cfg))
    return comps


def grid_trials(key: jax.Array, params: SimParams, cfg, count: int, sizes: tuple[int, ...]) -> dict:
    """``count`` trials drawn from the Fig. 2a grid, split evenly over the
    group sizes ``sizes``: each with an object of length 30 or 40 cm and mass
    N x 150 g or N x 163.3 g (each with probability 1/2) and the grid's start
    (half the group in front of each long side, or of each short side, with
    probability 1/2; :func:`scenarios.side_start`). Everything else is the
    evolution's: the boundless plane, ``cfg.steps`` steps, the trial ends at
    ``success_distance``. Returns ``{N: (keys (E_N,), bodies, params with
    leading axis E_N)}``; ``params`` supplies everything but the object."""
    per = count // len(sizes)
    out = {}
    for n in sizes:
        sim = cfg.sim_config().replace(n_robots=n)
        split = jax.vmap(lambda k: jax.random.split(k, 5))(jax.random.split(jax.random.fold_in(key, n), per))
        keys, k_len, k_mass, k_side, k_pose = (split[:, i] for i in range(5))
        draw = jax.vmap(jax.random.bernoulli)
        length = jnp.where(draw(k_len), OBJECT_LENGTHS[1], OBJECT_LENGTHS[0])
        mass = n * jnp.where(draw(k_mass), MASS_PER_ROBOT[1], MASS_PER_ROBOT[0])
        trial_params = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (per,) + x.shape), params)
        trial_params = trial_params.replace(obj_length=length.astype(jnp.float32), obj_mass=mass.astype(jnp.float32))

        def start(k, p, side, sim=sim):
            return scenarios.side_start(k, p, sim, side)

        along = jax.vmap(partial(start, side="long"))(k_pose, trial_params)
        across = jax.vmap(partial(start, side="short"))(k_pose, trial_params)
        on_long = draw(k_side)
        bodies = jax.tree_util.tree_map(
            lambda a, b: jnp.where(on_long.reshape((per,) + (1,) * (a.ndim - 1)), a, b), along, across)
        out[n] = (keys, bodies, trial_params)
    return out


def grid_components(key: jax.Array, pop: jnp.ndarray, params: SimParams, cfg, count: int,
                    sizes: tuple[int, ...]) -> list:
    """The components of :func:`grid_trials`, one (P, E_N, 3) per group size."""
    mask = cfg.input_mask()
    comps = []
    for n, (keys, bodies, trial_params) in grid_trials(key, params, cfg, count, sizes).items():
        sim = cfg.sim_config().replace(n_robots=n)
        final = run_population(keys, bodies, pop, trial_params, sim, cfg.policy(), cfg.steps, mask,
                               share=cfg.runs, params_batched=True)
        comps.append(_scaled(fitness_components(final, cfg.steps), n, cfg))
    return comps


@dataclasses.dataclass(frozen=True)
class PaperTrials:
    """MODEL.md section 4: ``cfg.trials`` trials of ``cfg.n_robots`` robots on
    a circle around the ``cfg.obj_length`` / ``cfg.obj_mass`` object."""

    name = "paper"

    def validate(self, cfg) -> None:
        pass

    def groups(self, cfg) -> tuple[int, ...]:
        return (cfg.n_robots,)

    def grid_trials(self, cfg) -> int:
        return 0

    def components(self, key, pop, params, cfg) -> jnp.ndarray:
        return jnp.concatenate(paper_components(key, pop, params, cfg, cfg.trials, (cfg.n_robots,)), -2)

    def describe(self, cfg) -> str:
        return f"{cfg.n_robots} robots, object {100 * cfg.obj_length:.0f} cm / {1000 * cfg.obj_mass:.0f} g"

    def to_json(self) -> dict:
        return {"name": self.name}


@dataclasses.dataclass(frozen=True)
class Fig2aTrials:
    """A named deviation: every trial of every generation drawn from the
    Fig. 2a grid (:func:`grid_trials`), split evenly over ``group_sizes``
    (empty: the grid's 3, 4, 5, 6)."""

    group_sizes: tuple[int, ...] = ()
    name = "fig2a"

    def validate(self, cfg) -> None:
        sizes = self.groups(cfg)
        _check_sizes(sizes, "group_sizes")
        if (cfg.obj_length, cfg.obj_mass) != (type(cfg).obj_length, type(cfg).obj_mass):
            raise ConfigError("trial_set fig2a draws every trial's object from the Fig. 2a grid; "
                              "obj_length and obj_mass (--length, --mass) do not apply")
        if cfg.trials % len(sizes):
            raise ConfigError(f"trial_set fig2a: the grid trials ({cfg.trials}) must be "
                              f"a multiple of the {len(sizes)} group sizes")

    def groups(self, cfg) -> tuple[int, ...]:
        return tuple(self.group_sizes) or FIG2A_GROUPS

    def grid_trials(self, cfg) -> int:
        return cfg.trials

    def components(self, key, pop, params, cfg) -> jnp.ndarray:
        return jnp.concatenate(grid_components(key, pop, params, cfg, cfg.trials, self.groups(cfg)), -2)

    def describe(self, cfg) -> str:
        sizes = self.groups(cfg)
        return (f"trial set fig2a (a deviation from the paper): {cfg.trials // len(sizes)} trials per group size "
                f"{', '.join(map(str, sizes))}, Fig. 2a objects and start sides")

    def to_json(self) -> dict:
        return {"name": self.name, "group_sizes": list(self.group_sizes)}


@dataclasses.dataclass(frozen=True)
class MixedTrials:
    """A named deviation: ``paper_trials`` of the paper's trials (group sizes
    ``paper_groups``, split evenly, empty: ``n_robots`` alone; a group of N
    gets the configured object with the same load per robot, ``obj_mass x N /
    n_robots``, and its f1 scaled to ``n_robots``, so a curriculum can add
    6-robot paper trials and keep its 4-robot ones as they were), the rest
    from the Fig. 2a grid (group sizes ``group_sizes``, empty: 3-6)."""

    paper_trials: int = 1
    paper_groups: tuple[int, ...] = ()
    group_sizes: tuple[int, ...] = ()
    name = "mixed"

    def validate(self, cfg) -> None:
        if not 1 <= self.paper_trials < cfg.trials:
            raise ConfigError(f"trial_set mixed: paper_trials must be in 1..trials-1 ({cfg.trials - 1}), "
                              f"got {self.paper_trials}")
        if self.paper_groups:
            _check_sizes(self.paper_groups, "paper_groups")
            if self.paper_trials % len(self.paper_groups):
                raise ConfigError(f"trial_set mixed: the paper trials ({self.paper_trials}) must be a multiple "
                                  f"of the {len(self.paper_groups)} paper_groups")
        sizes = self.groups(cfg)
        _check_sizes(sizes, "group_sizes")
        if self.grid_trials(cfg) % len(sizes):
            raise ConfigError(f"trial_set mixed: the grid trials ({self.grid_trials(cfg)}) must be "
                              f"a multiple of the {len(sizes)} group sizes")

    def groups(self, cfg) -> tuple[int, ...]:
        """The group sizes of the grid trials."""
        return tuple(self.group_sizes) or FIG2A_GROUPS

    def paper_trial_groups(self, cfg) -> tuple[int, ...]:
        return tuple(self.paper_groups) or (cfg.n_robots,)

    def grid_trials(self, cfg) -> int:
        return cfg.trials - self.paper_trials

    def components(self, key, pop, params, cfg) -> jnp.ndarray:
        comps = grid_components(key, pop, params, cfg, self.grid_trials(cfg), self.groups(cfg))
        # the paper trials' keys apart from the grid's (fold_in 0 is no group size)
        comps += paper_components(jax.random.fold_in(key, 0), pop, params, cfg, self.paper_trials,
                                  self.paper_trial_groups(cfg))
        return jnp.concatenate(comps, -2)

    def describe(self, cfg) -> str:
        sizes = self.groups(cfg)
        groups = ", ".join(f"{n} robots / {1000 * cfg.obj_mass * n / cfg.n_robots:.0f} g"
                           for n in self.paper_trial_groups(cfg))
        return (f"trial set mixed (a deviation from the paper): {self.grid_trials(cfg) // len(sizes)} trials per "
                f"group size {', '.join(map(str, sizes))}, Fig. 2a objects and start sides; {self.paper_trials} "
                f"paper trials (object {100 * cfg.obj_length:.0f} cm; {groups})")

    def to_json(self) -> dict:
        return {"name": self.name, "paper_trials": self.paper_trials, "paper_groups": list(self.paper_groups),
                "group_sizes": list(self.group_sizes)}


def object_params(spec: str, params: SimParams):
    """(shape, params) of an object spec (:func:`jaxtransport.world.shapes.parse`):
    ``box:L,W`` is the paper's cuboid of that size (shape None), any other
    spec a :class:`~jaxtransport.world.shapes.Shape` whose size the params
    name (``obj_length`` / ``obj_width``, labels only)."""
    from jaxtransport.world import shapes

    shape = shapes.parse(spec)
    if shape is None:
        length, width = shapes.box_size(spec)
    else:
        length, width = shapes.size(shape)
    return shape, params.replace(obj_length=jnp.asarray(length, jnp.float32), obj_width=jnp.asarray(width, jnp.float32))


@dataclasses.dataclass(frozen=True)
class ShapesTrials:
    """A named deviation, beyond the paper: the paper's trials (``n_robots``
    on a circle around the object, the boundless plane, ``obj_mass``) split
    evenly over the objects ``objects`` (shape specs, e.g. ``disc:0.1``,
    ``l-shape:0.3,0.2,0.06``, ``box:0.3,0.06`` for the paper's cuboid): one
    compiled rollout per shape. The trials of object ``i`` draw their keys
    from ``fold_in(key, 1000 + i)``."""

    objects: tuple[str, ...] = ()
    name = "shapes"

    def validate(self, cfg) -> None:
        if not self.objects:
            raise ConfigError("trial_set shapes needs objects (--objects \"SPEC SPEC ...\")")
        if len(set(self.objects)) != len(self.objects):
            raise ConfigError(f"trial_set shapes: objects must be distinct, got {list(self.objects)}")
        for spec in self.objects:
            object_params(spec, cfg.sim_params())  # a bad shape: ConfigError
        if cfg.trials % len(self.objects):
            raise ConfigError(f"trial_set shapes: the trials ({cfg.trials}) must be a multiple of the "
                              f"{len(self.objects)} objects")

    def groups(self, cfg) -> tuple[int, ...]:
        return (cfg.n_robots,)

    def grid_trials(self, cfg) -> int:
        return 0

    def components(self, key, pop, params, cfg) -> jnp.ndarray:
        mask = cfg.input_mask()
        per = cfg.trials // len(self.objects)
        comps = []
        for i, spec in enumerate(self.objects):
            shape, p = object_params(spec, params)
            sim = cfg.sim_config().replace(shape=shape)
            keys = jax.random.split(jax.random.fold_in(key, 1000 + i), per)
            bodies = jax.vmap(lambda k, p=p, sim=sim: scenarios.evolution_start(k, p, sim))(keys)
            final = run_population(keys, bodies, pop, p, sim, cfg.policy(), cfg.steps, mask, share=cfg.runs)
            comps.append(fitness_components(final, cfg.steps))
        return jnp.concatenate(comps, -2)

    def describe(self, cfg) -> str:
        return (f"trial set shapes (a deviation from the paper): {cfg.n_robots} robots, "
                f"{cfg.trials // len(self.objects)} trials around each of {', '.join(self.objects)}, "
                f"{1000 * cfg.obj_mass:.0f} g")

    def to_json(self) -> dict:
        return {"name": self.name, "objects": list(self.objects)}
