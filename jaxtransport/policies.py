"""Controllers that plug into the same rollout code.

A :class:`Policy` is a pair of pure functions over a parameter pytree
``theta`` (for the CTRNN, the genotype):

* ``init(theta, n_robots) -> pstate``: called at the start of every trial;
* ``act(theta, pstate, inputs, key) -> (pstate, wheels)``: inputs (N, 15) in
  [0, 1], wheels (N, 2) = (left, right) commands in [-1, 1] (times v_max).

Policies are static (hashable) arguments of the rollout; theta is traced, so
populations of genotypes are vmapped over.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

from jaxtransport import ctrnn


class Policy(NamedTuple):
    name: str
    init: Callable[[Any, int], Any]
    act: Callable[[Any, Any, jnp.ndarray, jax.Array], tuple[Any, jnp.ndarray]]


def _ctrnn_init(genotype, n_robots):
    return ctrnn.decode(genotype), ctrnn.reset(n_robots)


def _ctrnn_act(genotype, pstate, inputs, key):
    del genotype, key
    p, y = pstate
    y, wheels = ctrnn.step(p, y, inputs)
    return (p, y), wheels


#: The evolved controller: theta is a genotype (165,) of genes in [0, 1].
CTRNN = Policy("ctrnn", _ctrnn_init, _ctrnn_act)


def _const_init(theta, n_robots):
    return jnp.zeros(())


def _const_act(theta, pstate, inputs, key):
    del key
    return pstate, jnp.broadcast_to(jnp.asarray(theta, jnp.float32), (inputs.shape[0], 2))


#: A constant command: theta is (2,) or (N, 2) wheel commands in [-1, 1]. With
#: theta = (1, 1) this is the scripted pusher of the calibration checks.
CONSTANT = Policy("constant", _const_init, _const_act)


def _random_act(theta, pstate, inputs, key):
    return pstate, jax.random.uniform(key, (inputs.shape[0], 2), minval=-1.0, maxval=1.0)


#: Uniform random commands every step (theta unused): for invariant tests.
RANDOM = Policy("random", _const_init, _random_act)

POLICIES = {p.name: p for p in (CTRNN, CONSTANT, RANDOM)}
