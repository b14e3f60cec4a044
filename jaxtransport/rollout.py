"""Trials: one trial is a ``lax.scan`` over control steps; batches are vmapped.

Each control step: read the 15 inputs from the current state (optic flow is
the displacement over the previous step), run the policy, add motor noise,
advance the physics ``substeps`` times, update the optic flow. A trial whose
object has moved ``success_distance`` from its start is frozen from then on
(its state, step count and trace stop changing).
"""

from __future__ import annotations

import os
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp

from jaxtransport import parallel
from jaxtransport.config import SimConfig, SimParams
from jaxtransport.policies import Policy
from jaxtransport.sensors import observe
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.geometry import box_disc_contact, to_local
from jaxtransport.world.physics import Bodies, control_step, penetration

CONTACT_DISTANCE = 0.005  # m (C): a robot "touches" a body within 5 mm of it

#: Batches smaller than this are padded (by repeating trials) before they run
#: on the CPU backend, but only when XLA's CPU fusion emitters are on (the
#: user opted out of jaxtransport's XLA default, see ``jaxtransport/__init__``).
#: Measured with jax 0.10 on a 2-core CPU: with the emitters on, XLA:CPU emits
#: fast fusions (YNNPACK) only for arrays of >= ~2048 elements, so a padded
#: batch of 2048 trials finishes sooner than an unpadded one of 300; with the
#: emitters off, small batches are fast and padding only costs (160 trials:
#: 26.8k env-steps/s unpadded, 1.7k padded). Padding never changes a trial's
#: result (trials are independent). Set to 0 to disable.
MIN_CPU_BATCH = 0 if "xla_cpu_use_fusion_emitters=false" in os.environ.get("XLA_FLAGS", "") else 2048


def _padded_size(n: int, share: int = 1) -> int:
    """Padded batch size for ``n`` trials when this call is one of ``share``
    vmapped copies (e.g. evolutionary runs) that together form the batch."""
    target = -(-MIN_CPU_BATCH // share)
    if jax.default_backend() != "cpu" or n >= target:
        return n
    return target


def _pad(tree: Any, n: int, axis: int = 0) -> Any:
    """Repeat the leading entries of every leaf along ``axis`` up to length ``n``."""

    def one(x):
        m = x.shape[axis]
        if m == n:
            return x
        idx = jnp.arange(n) % m
        return jnp.take(x, idx, axis=axis)

    return jax.tree_util.tree_map(one, tree)


def _unpad(tree: Any, n: int, axis: int = 0) -> Any:
    return jax.tree_util.tree_map(lambda x: jax.lax.slice_in_dim(x, 0, n, axis=axis), tree)


@pytree_dataclass
class TrialState:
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


def init_trial(bodies: Bodies) -> TrialState:
    n = bodies.robot_pos.shape[0]
    return TrialState(
        bodies=bodies,
        flow=jnp.zeros((n, 2), jnp.float32),
        obj_start=bodies.obj_pos,
        steps=jnp.zeros((), jnp.int32),
        done=jnp.zeros((), bool),
    )


def contacts(b: Bodies, params: SimParams, cfg: SimConfig):
    """(touch_object (N,), touch_robot (N, N)) within CONTACT_DISTANCE."""
    half = jnp.stack([params.obj_length, params.obj_width]) / 2
    _, pen, _ = box_disc_contact(to_local(b.robot_pos, b.obj_pos, b.obj_theta), half, params.robot_radius)
    touch_obj = pen > -CONTACT_DISTANCE
    d = b.robot_pos[None] - b.robot_pos[:, None]
    dist = jnp.sqrt(jnp.sum(d * d, -1) + 1e-12)
    touch_rr = (dist - 2 * params.robot_radius < CONTACT_DISTANCE) & ~jnp.eye(cfg.n_robots, dtype=bool)
    return touch_obj, touch_rr


def _counter_push(b: Bodies, params: SimParams, cfg: SimConfig) -> SimParams:
    """The non-static test (Table 1): while robots touch the object, a hand
    pushes the object against their mean heading with ``counter_force`` N, as
    long as the object moves slower than ``counter_speed`` m/s that way."""
    if not cfg.counter_push:
        return params
    touch, _ = contacts(b, params, cfg)
    heading = jnp.stack([jnp.cos(b.robot_theta), jnp.sin(b.robot_theta)], -1)
    d = -jnp.sum(jnp.where(touch[:, None], heading, 0.0), 0)
    norm = jnp.sqrt(jnp.sum(d * d) + 1e-12)
    d = d / norm
    active = touch.any() & (norm > 1e-3) & (jnp.dot(b.obj_vel, d) < params.counter_speed)
    force = jnp.where(active, params.counter_force * d, 0.0)
    return params.replace(ext_force=params.ext_force + force)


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
    """Run one trial of ``steps`` control steps.

    Returns ``(final TrialState, Trace or None)``. ``key`` drives all noise of
    the trial; ``mask`` (15,) zeroes ablated inputs; ``record`` is one of
    ``RECORD_MODES`` (False: final state only).
    """
    if record not in RECORD_MODES:
        raise ValueError(f"record must be one of {RECORD_MODES}, got {record!r}")
    state = init_trial(bodies)
    pstate = policy.init(theta, cfg.n_robots)

    def body(carry, t):
        s, ps = carry
        k_obs, k_act, k_mot = jax.random.split(jax.random.fold_in(key, t), 3)
        b = s.bodies
        x = observe(k_obs, b, s.flow, params, cfg, mask)
        ps_new, cmd = policy.act(theta, ps, x, k_act)
        cmd = jnp.clip(cmd, -1.0, 1.0)
        noise = 1.0 + params.motor_noise * jax.random.uniform(k_mot, cmd.shape, minval=-1.0, maxval=1.0)
        nb = control_step(b, cmd * noise * params.v_max, _counter_push(b, params, cfg), cfg)
        flow = to_local(nb.robot_pos, b.robot_pos, b.robot_theta)
        disp = jnp.linalg.norm(nb.obj_pos - s.obj_start)
        new = s.replace(bodies=nb, flow=flow, steps=s.steps + 1, done=disp >= params.success_distance)
        # a finished trial is frozen: keep its old state
        new = jax.tree_util.tree_map(lambda a, o: jnp.where(s.done, o, a), new, s)
        ps_new = jax.tree_util.tree_map(lambda a, o: jnp.where(s.done, o, a), ps_new, ps)
        if record:
            tb = new.bodies
            to, tr = contacts(tb, params, cfg)
            full = record is True
            rec = Trace(
                obj_pos=tb.obj_pos,
                obj_theta=tb.obj_theta,
                robot_pos=tb.robot_pos,
                robot_theta=tb.robot_theta,
                touch_object=to,
                touch_robot=tr,
                done=new.done,
                inputs=x if full else None,
                wheels=cmd if full else None,
                penetration=penetration(tb, params, cfg) if full else None,
            )
        else:
            rec = None
        return (new, ps_new), rec

    (final, _), trace = jax.lax.scan(body, (state, pstate), jnp.arange(steps))
    return final, trace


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

    def fn(k, b, th, p, m):
        return run_trial(k, b, th, p, cfg, policy, steps, record, m)

    return jax.vmap(fn, in_axes=(0, 0, None, 0 if params_batched else None, None))(keys, bodies, theta, params, mask)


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
    leading axis E): final states (G, E)."""

    def fn(k, b, th, p, m):
        return run_trial(k, b, th, p, cfg, policy, steps, False, m)

    per_trial = jax.vmap(fn, in_axes=(0, 0, None, 0 if params_batched else None, None))
    per_geno = jax.vmap(per_trial, in_axes=(None, None, 0, None, None))
    final, _ = per_geno(keys, bodies, thetas, params, mask)
    return final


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
):
    """Trials batched along the leading axis of ``keys`` and ``bodies`` (jitted).

    Returns ``(final TrialState, Trace or None)`` with that leading axis.
    ``theta`` is shared by all trials; so is ``params`` unless
    ``params_batched``, in which case every leaf of ``params`` has the same
    leading axis as ``keys`` (one object, friction, noise level... per trial)."""
    n = keys.shape[0]
    m = _padded_size(n)
    keys_p, bodies_p = (_pad(keys, m), _pad(bodies, m)) if m != n else (keys, bodies)
    if params_batched and m != n:
        params = _pad(params, m)
    # independent trials: split the batch across the devices when it divides
    keys_p, bodies_p = parallel.shard((keys_p, bodies_p))
    if params_batched:
        params = parallel.shard(params)
    cfg = parallel.resolve_unroll(cfg, m)
    final, trace = _run_batch(keys_p, bodies_p, theta, params, cfg, policy, steps, record, mask, params_batched)
    if m != n:
        final = _unpad(final, n)
        trace = None if trace is None else _unpad(trace, n)
    return final, trace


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
    ``params_batched``): final states (G, E). Usable inside jit (padding is
    decided from static shapes); ``share`` is the number of vmapped copies of
    this call (independent runs) that share the batch. Placing the inputs
    across devices is the caller's part (``parallel.shard``).

    A batch larger than ``parallel.CHUNK_TRIALS`` trials per device runs as
    a sequence of chunks of genotypes (``parallel.chunks``), so that one
    chunk's state stays in the CPU caches; with ``cfg.unroll`` None the
    solver loop is chosen for the trials of one chunk
    (``parallel.resolve_unroll``)."""
    g, e = jax.tree_util.tree_leaves(thetas)[0].shape[0], keys.shape[0]
    m = _padded_size(g * e, share)
    g_pad = -(-m // e) if m != g * e else g
    th = _pad(thetas, g_pad) if g_pad != g else thetas
    th = parallel.shard(th)  # genotypes across devices (a no-op inside jit)
    n_chunks, cfg = parallel.population_plan(cfg, g_pad, e * share)
    if n_chunks == 1:
        final = _run_population(keys, bodies, th, params, cfg, policy, steps, mask, params_batched)
    else:
        # interleaved chunks: chunk c holds genotypes c, c + n_chunks, ...; a
        # genotype axis split across devices stays split within every chunk
        def split(x):
            x = x.reshape((g_pad // n_chunks, n_chunks) + x.shape[1:])
            return jnp.swapaxes(x, 0, 1)

        def merge(x):
            return jnp.swapaxes(x, 0, 1).reshape((g_pad,) + x.shape[2:])

        def one_chunk(th_c):
            return _run_population(keys, bodies, th_c, params, cfg, policy, steps, mask, params_batched)

        final = jax.lax.map(one_chunk, jax.tree_util.tree_map(split, th))
        final = jax.tree_util.tree_map(merge, final)
    return _unpad(final, g) if g_pad != g else final
