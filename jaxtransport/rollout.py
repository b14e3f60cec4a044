"""Trials: batches of trials run as one ``lax`` loop over control steps.

Each control step: read the 15 inputs from the current state (optic flow is
the displacement over the previous step), run the policy, then
:func:`jaxtransport.env.step` (motor noise, physics, optic flow, the success
test; the same step the brax environment runs). A trial whose object has
moved ``success_distance`` from its start is frozen from then on (its state,
step count and trace stop changing).

The loop runs on the batch-minor :class:`~jaxtransport.world.bodies.World`
(trials as the last axis of every array: sensors, controller, noise and
physics alike); the callers' layout (a leading trial axis, :class:`Bodies`
per trial) is converted once on the way in and once on the way out, never
per step. A population (genotypes x shared trials) is flattened into one
trial axis. Random numbers come from :mod:`jaxtransport.noise`: a trial's
noise depends only on its key and the step.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import env, noise, parallel
from jaxtransport.config import SimConfig, SimParams
from jaxtransport.env import contacts
from jaxtransport.policies import Policy
from jaxtransport.sensors import N_NOISE
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.bodies import Bodies, World, from_world, to_world
from jaxtransport.world.step import penetration

#: Host-side chunks (:func:`chunk_size`, :func:`chunked`): at most this many
#: trials per compiled call (C) ...
MAX_CHUNK = 2048
#: ... and at most this many bytes of recorded trace per call (C)
TRACE_BUDGET = 256 * 2**20

@pytree_dataclass
class TrialState:
    """Final state of a trial (leading batch axes as the caller's)."""

    bodies: Bodies
    flow: jnp.ndarray  # (N, 2) m, last step's displacement in the robot frame
    obj_start: jnp.ndarray  # (2,) m
    steps: jnp.ndarray  # () int32, control steps used
    done: jnp.ndarray  # () bool, object reached success_distance


@pytree_dataclass
class Trace:
    """Per-step record of one trial (leading axis: steps).

    ``record=True`` fills every field; ``record="events"`` only the poses,
    contacts and ``done`` that the behavioural events need (the others are
    None), about a fifth of the memory."""

    obj_pos: jnp.ndarray  # (T, 2)
    obj_theta: jnp.ndarray  # (T,)
    robot_pos: jnp.ndarray  # (T, N, 2)
    robot_theta: jnp.ndarray  # (T, N)
    touch_object: jnp.ndarray  # (T, N) bool, surface within 5 mm of the object
    touch_robot: jnp.ndarray  # (T, N, N) bool, surfaces within 5 mm
    done: jnp.ndarray  # (T,) bool
    inputs: jnp.ndarray | None = None  # (T, N, 15) what the controller read at step t
    wheels: jnp.ndarray | None = None  # (T, N, 2) commands in [-1, 1] before motor noise
    penetration: jnp.ndarray | None = None  # (T,) m, deepest overlap after the step


RECORD_MODES = (False, True, "events")


def simulate(seeds, world: World, th, params: SimParams, cfg: SimConfig, policy: Policy, steps: int,
             record: bool | str = False, mask=None):
    """Run a batch of trials for ``steps`` control steps, batch-minor.

    ``seeds`` (2, *B) uint32 (:func:`noise.trial_seeds`); ``th`` from
    ``policy.prepare``; ``params`` leaves scalars or (*B,). Returns
    ``(world, (fx, fy), steps_used, done, trace)`` with ``trace`` a dict of
    per-step arrays (steps, ..., *B), or None."""
    if record not in RECORD_MODES:
        raise ValueError(f"record must be one of {RECORD_MODES}, got {record!r}")
    n = cfg.n_robots
    carry0 = (env.reset(world), policy.init(th, n, world.ox.shape))

    def step(t, carry):
        s, ps = carry
        u = env.noise_at(seeds, t, n, policy.n_random)
        x = env.observe(s, u, params, cfg, mask)
        rand = u[N_NOISE + 2:] if policy.n_random else None
        ps_new, cmd = policy.act(th, ps, x, rand, params.dt)
        new = (env.step(s, cmd, u, params, cfg), env.freeze(s.done, ps_new, ps))  # env.step clips cmd
        return new, (x, jnp.clip(cmd, -1.0, 1.0))  # the commands as the trace records them

    if not record:
        final = jax.lax.fori_loop(0, steps, lambda t, c: step(t, c)[0], carry0)
        trace = None
    else:
        def body(carry, t):
            new, (x, cmd) = step(t, carry)
            w, done = new[0].world, new[0].done
            to, tr = contacts(w, params, cfg)
            rec = dict(ox=w.ox, oy=w.oy, oth=w.oth, rx=w.rx, ry=w.ry, rth=w.rth, touch_object=to,
                       touch_robot=tr, done=done)
            if record is True:
                rec.update(inputs=x, wheels=cmd, penetration=penetration(w, params, cfg))
            return new, rec

        final, trace = jax.lax.scan(body, carry0, jnp.arange(steps))
    s, _ = final
    return s.world, (s.fx, s.fy), s.used, s.done, trace


def _trace_to_major(tr: dict | None) -> Trace | None:
    """Per-step batch-minor records (S, ..., T) -> a :class:`Trace` (T, S, ...)."""
    if tr is None:
        return None
    last = lambda x: jnp.moveaxis(x, -1, 0)  # noqa: E731  (S, ..., T) -> (T, S, ...)
    robot_pos = jnp.moveaxis(jnp.stack([tr["rx"], tr["ry"]], -1), -2, 0)  # (S, N, T, 2) -> (T, S, N, 2)
    out = Trace(
        obj_pos=jnp.moveaxis(jnp.stack([tr["ox"], tr["oy"]], -1), -2, 0),
        obj_theta=last(tr["oth"]),
        robot_pos=robot_pos,
        robot_theta=last(tr["rth"]),
        touch_object=last(tr["touch_object"]),
        touch_robot=last(tr["touch_robot"]),
        done=last(tr["done"]),
    )
    if "inputs" in tr:
        out = out.replace(
            inputs=jnp.moveaxis(tr["inputs"], (1, 3), (3, 0)),  # (S, 15, N, T) -> (T, S, N, 15)
            wheels=jnp.moveaxis(tr["wheels"], (1, 3), (3, 0)),
            penetration=last(tr["penetration"]),
        )
    return out


def params_minor(params: SimParams) -> SimParams:
    """Per-trial parameters (every leaf with a leading trial axis) with that
    axis moved last, as the batch-minor step reads them."""
    return jax.tree_util.tree_map(lambda x: jnp.moveaxis(x, 0, -1), params)


def _final_state(w: World, flow, used, done, obj_start) -> TrialState:
    fx, fy = flow
    return TrialState(
        bodies=from_world(w),
        flow=jnp.moveaxis(jnp.stack([fx, fy], -1), -2, 0),
        obj_start=obj_start,
        steps=used,
        done=done,
    )


def run_trial(
    key: jax.Array,
    bodies: Bodies,
    theta: Any,
    params: SimParams,
    cfg: SimConfig,
    policy: Policy,
    steps: int,
    record: bool | str = False,
    mask: jnp.ndarray | None = None,
):
    """One trial of ``steps`` control steps (a batch of one).

    Returns ``(final TrialState, Trace or None)``. ``key`` drives all noise of
    the trial; ``mask`` (15,) zeroes ablated inputs; ``record`` is one of
    ``RECORD_MODES`` (False: final state only)."""
    one = jax.tree_util.tree_map(lambda x: x[None], (key, bodies))
    final, trace = _batch(one[0], one[1], theta, params, cfg, policy, steps, record, mask, False)
    strip = lambda t: None if t is None else jax.tree_util.tree_map(lambda x: x[0], t)  # noqa: E731
    return strip(final), strip(trace)


def _batch(keys, bodies, theta, params, cfg, policy, steps, record, mask, params_batched):
    seeds = noise.trial_seeds(keys)
    world = to_world(bodies, cfg)
    pm = params_minor(params) if params_batched else params
    th = policy.prepare(theta, False)
    w, flow, used, done, tr = simulate(seeds, world, th, pm, cfg, policy, steps, record, mask)
    return _final_state(w, flow, used, done, bodies.obj_pos), _trace_to_major(tr)


@partial(jax.jit, static_argnames=("cfg", "policy", "steps", "record", "params_batched"))
def _run_batch(
    keys: jax.Array,
    bodies: Bodies,
    theta: Any,
    params: SimParams,
    cfg: SimConfig,
    policy: Policy,
    steps: int,
    record: bool | str = False,
    mask: jnp.ndarray | None = None,
    params_batched: bool = False,
):
    """Trials batched along the leading axis of ``keys`` and ``bodies``."""
    return _batch(keys, bodies, theta, params, cfg, policy, steps, record, mask, params_batched)


def population_inputs(keys, bodies: Bodies, thetas: Any, params: SimParams, cfg: SimConfig, policy: Policy,
                      params_batched: bool = False):
    """:func:`simulate`'s inputs for every genotype of ``thetas`` (leading
    axis G) on the same E trials (``keys`` (E,), ``bodies`` and, if
    ``params_batched``, ``params`` with leading axis E), flattened into one
    batch-minor batch of G x E trials, trial ``g * E + e``: ``(seeds, world,
    params, prepared thetas)``."""
    g = jax.tree_util.tree_leaves(thetas)[0].shape[0]
    e = keys.shape[0]
    tile = lambda x: jnp.tile(x, (1,) * (x.ndim - 1) + (g,))  # noqa: E731  (..., E) -> (..., G*E)
    seeds = tile(noise.trial_seeds(keys))
    world = jax.tree_util.tree_map(tile, to_world(bodies, cfg))
    pm = jax.tree_util.tree_map(tile, params_minor(params)) if params_batched else params
    th = policy.prepare(jax.tree_util.tree_map(lambda x: jnp.repeat(x, e, 0), thetas), True)
    return seeds, world, pm, th


@partial(jax.jit, static_argnames=("cfg", "policy", "steps", "params_batched"))
def _run_population(
    keys: jax.Array,
    bodies: Bodies,
    thetas: Any,
    params: SimParams,
    cfg: SimConfig,
    policy: Policy,
    steps: int,
    mask: jnp.ndarray | None = None,
    params_batched: bool = False,
) -> TrialState:
    """Every genotype of ``thetas`` (leading axis G) on the same E trials
    (``keys`` (E,), ``bodies`` and, if ``params_batched``, ``params`` with
    leading axis E): final states (G, E). The G x E trials run as one
    batch-minor batch, trial ``g * E + e``."""
    g = jax.tree_util.tree_leaves(thetas)[0].shape[0]
    e = keys.shape[0]
    seeds, world, pm, th = population_inputs(keys, bodies, thetas, params, cfg, policy, params_batched)
    w, flow, used, done, _ = simulate(seeds, world, th, pm, cfg, policy, steps, False, mask)
    start = jnp.broadcast_to(bodies.obj_pos[None], (g,) + bodies.obj_pos.shape)
    final = _final_state(w, flow, used, done, start.reshape((g * e, 2)))
    return jax.tree_util.tree_map(lambda x: x.reshape((g, e) + x.shape[1:]), final)


def run_batch(
    keys,
    bodies,
    theta,
    params,
    cfg: SimConfig,
    policy: Policy,
    steps: int,
    record: bool | str = False,
    mask=None,
    params_batched: bool = False,
    device=None,
):
    """Trials batched along the leading axis of ``keys`` and ``bodies`` (jitted).

    Returns ``(final TrialState, Trace or None)`` with that leading axis, as
    device arrays that are still being computed (JAX dispatches
    asynchronously). ``theta`` is shared by all trials; so is ``params``
    unless ``params_batched``, in which case every leaf of ``params`` has the
    same leading axis as ``keys`` (one object, friction, noise level... per
    trial). ``device``: run the whole batch on that one device instead of
    splitting it across all (several small batches then run side by side)."""
    n = keys.shape[0]
    if device is not None:
        keys, bodies, theta, params, mask = jax.device_put((keys, bodies, theta, params, mask), device)
    else:
        # independent trials: split the batch across the devices when it divides
        keys, bodies = parallel.shard((keys, bodies))
        if params_batched:
            params = parallel.shard(params)
    cfg = parallel.resolve_unroll(cfg, n if device is None else n * parallel.n_devices())
    return _run_batch(keys, bodies, theta, params, cfg, policy, steps, record, mask, params_batched)


def run_population(
    keys,
    bodies,
    thetas,
    params,
    cfg: SimConfig,
    policy: Policy,
    steps: int,
    mask=None,
    share: int = 1,
    params_batched: bool = False,
) -> TrialState:
    """Every genotype of ``thetas`` (leading axis G) on the same E trials
    (``keys`` (E,), ``bodies`` with leading axis E, and ``params`` too when
    ``params_batched``): final states (G, E). Usable inside jit; ``share`` is the number of vmapped copies of
    this call (independent runs) that share the batch. Placing the inputs
    across devices is the caller's part (``parallel.shard``).

    A batch larger than ``parallel.CHUNK_TRIALS`` trials per device runs as
    a sequence of chunks of genotypes (``parallel.chunks``), so that one
    chunk's state stays in the CPU caches; with ``cfg.unroll`` None the
    solver loop is chosen for the trials of one chunk
    (``parallel.resolve_unroll``)."""
    g, e = jax.tree_util.tree_leaves(thetas)[0].shape[0], keys.shape[0]
    th = parallel.shard(thetas)  # genotypes across devices (a no-op inside jit)
    n_chunks, cfg = parallel.population_plan(cfg, g, e * share)
    if n_chunks == 1:
        final = _run_population(keys, bodies, th, params, cfg, policy, steps, mask, params_batched)
    else:
        # interleaved chunks: chunk c holds genotypes c, c + n_chunks, ...; a
        # genotype axis split across devices stays split within every chunk
        def split(x):
            x = x.reshape((g // n_chunks, n_chunks) + x.shape[1:])
            return jnp.swapaxes(x, 0, 1)

        def merge(x):
            return jnp.swapaxes(x, 0, 1).reshape((g,) + x.shape[2:])

        def one_chunk(th_c):
            return _run_population(keys, bodies, th_c, params, cfg, policy, steps, mask, params_batched)

        final = jax.lax.map(one_chunk, jax.tree_util.tree_map(split, th))
        final = jax.tree_util.tree_map(merge, final)
    return final


# --- host-side chunks ----------------------------------------------------------
#
# Every batch of trials goes through one splitter: ``run_batch`` and
# ``run_population`` place a batch across the devices (``parallel.shard``) and
# split a large population into in-program chunks (``parallel.population_plan``);
# callers with more trials than one compiled call should hold (recorded traces,
# thousands of candidates) cut them into host-side chunks of a fixed size with
# :func:`chunk_size` and :func:`chunked`, so that one program serves every chunk.


_TRACE_BYTES: dict = {}  # (cfg, policy, steps, record, params_batched, input layout) -> bytes per trial


def trace_bytes(keys, bodies, theta, params, cfg: SimConfig, policy: Policy, steps: int, record: bool | str,
                mask=None, params_batched: bool = False) -> int:
    """Bytes of recorded trace per trial of ``run_batch`` with these
    arguments, read off the layout of the trace it returns (abstract
    evaluation: nothing runs; ~0.15 s of tracing, so the answer is kept per
    config and input layout). 0 without ``record``."""
    if not record:
        return 0
    first = lambda x: x[:1]  # noqa: E731
    one = (keys[:1], jax.tree_util.tree_map(first, bodies), theta,
           jax.tree_util.tree_map(first, params) if params_batched else params, mask)
    leaves, tree = jax.tree_util.tree_flatten(one)
    key = (cfg, policy, steps, record, params_batched, tree,
           tuple((tuple(np.shape(x)), str(getattr(x, "dtype", type(x)))) for x in leaves))
    if key not in _TRACE_BYTES:
        _, trace = jax.eval_shape(lambda k, b, th, p, m: _batch(k, b, th, p, cfg, policy, steps, record, m,
                                                                params_batched), *one)
        _TRACE_BYTES[key] = sum(x.size * x.dtype.itemsize for x in jax.tree_util.tree_leaves(trace))
    return _TRACE_BYTES[key]


def chunk_size(n_items: int, trials_per_item: int = 1, trace_bytes_per_trial: int = 0) -> int:
    """Items per host-side call: all ``n_items`` when they fit, else the most
    that keep a call within ``MAX_CHUNK`` trials (an item is a trial, or a
    genotype with ``trials_per_item`` trials) and ``TRACE_BUDGET`` bytes of
    trace (at least 8 trials' worth, at least one item)."""
    limit = max(1, MAX_CHUNK // max(1, trials_per_item))
    if trace_bytes_per_trial:
        per_item = trace_bytes_per_trial * max(1, trials_per_item)
        limit = min(limit, max(max(1, 8 // max(1, trials_per_item)), TRACE_BUDGET // per_item))
    return max(1, min(n_items, limit))


def chunked(n_items: int, size: int):
    """``(start, index, m)`` for each host-side chunk of ``size`` items
    covering ``n_items``: ``index`` (size,) the items of the chunk, the last
    chunk padded by wrapping around (so every chunk has one shape, one
    compile), ``m`` how many of them are new (the rest are padding)."""
    for start in range(0, n_items, size):
        yield start, np.arange(start, start + size) % n_items, min(size, n_items - start)
