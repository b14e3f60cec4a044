"""Controllers that plug into the same rollout code, batch-minor.

A :class:`Policy` is four pure functions over a parameter pytree ``theta``
(for the CTRNN, the genotype):

* ``prepare(theta, batched) -> th``: lay ``theta`` out for the hot path once
  per rollout: trailing axes broadcast against (N, *B) arrays. ``batched``:
  every leaf of ``theta`` has a leading trial axis T (a population flattened
  with its trials), moved to the end;
* ``init(th, n_robots, batch_shape) -> pstate``: at the start of every trial;
* ``act(th, pstate, inputs, rand, dt) -> (pstate, wheels)``: inputs
  (15, N, *B) in [0, 1], wheels (2, N, *B) = (left, right) commands in
  [-1, 1] (times v_max); ``rand``: (n_random, N, *B) uniform numbers in
  [-1, 1) drawn for the policy (None when it draws none); ``dt`` the control
  step (s, ``SimParams.dt``).

Policies are static (hashable) arguments of the rollout; theta is traced, so
populations of genotypes are vmapped over or flattened into the batch.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax.numpy as jnp

from jaxtransport import ctrnn


class Policy(NamedTuple):
    name: str
    prepare: Callable[[Any, bool], Any]
    init: Callable[[Any, int, tuple], Any]
    act: Callable[..., tuple[Any, jnp.ndarray]]
    n_random: int = 0


def _ctrnn_prepare(genotype, batched):
    g = jnp.asarray(genotype, jnp.float32)
    return ctrnn.expand(ctrnn.decode(g.T if batched else g), batched)


def _ctrnn_init(p, n_robots, batch_shape):
    return jnp.zeros((ctrnn.N_HIDDEN, n_robots) + tuple(batch_shape), jnp.float32)


def _ctrnn_act(p, y, inputs, rand, dt):
    del rand
    return ctrnn.step_minor(p, y, inputs, dt)


#: The evolved controller: theta is a genotype (165,) of genes in [0, 1].
CTRNN = Policy("ctrnn", _ctrnn_prepare, _ctrnn_init, _ctrnn_act)


def _const_prepare(theta, batched):
    """(2,) or (N, 2) commands -> (2, 1 or N, 1); batched (T, 2) or (T, N, 2) -> (2, 1 or N, T)."""
    th = jnp.asarray(theta, jnp.float32)
    if batched:
        th = th if th.ndim == 3 else th[:, None, :]  # (T, N or 1, 2)
        return jnp.moveaxis(th, (2, 1, 0), (0, 1, 2))
    th = th if th.ndim == 2 else th[None]  # (N or 1, 2)
    return th.T[:, :, None]


def _const_init(th, n_robots, batch_shape):
    return jnp.zeros(tuple(batch_shape), jnp.float32)


def _const_act(th, pstate, inputs, rand, dt):
    return pstate, jnp.broadcast_to(th, (2,) + inputs.shape[1:])


#: A constant command: theta is (2,) or (N, 2) wheel commands in [-1, 1]. With
#: theta = (1, 1) this is the scripted pusher of the calibration checks.
CONSTANT = Policy("constant", _const_prepare, _const_init, _const_act)


def _random_act(th, pstate, inputs, rand, dt):
    return pstate, rand


#: Uniform random commands every step (theta unused): for invariant tests.
RANDOM = Policy("random", _const_prepare, _const_init, _random_act, n_random=2)

POLICIES = {p.name: p for p in (CTRNN, CONSTANT, RANDOM)}
