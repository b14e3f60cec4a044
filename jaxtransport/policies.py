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

An evolvable policy (a *controller*) also has a genotype layout:
``n_genes`` genes in [0, 1] that its ``prepare`` maps to its parameters.
:func:`controller` builds the shipped ones by name: ``ctrnn`` (the paper's,
``hidden`` internal neurons, 6 by default: :data:`CTRNN`), ``mlp`` (a
feed-forward network, one tanh hidden layer of ``hidden`` units) and
``linear`` (a reactive map from the 15 inputs to the wheels); or a user's
``module:ATTRIBUTE`` naming a :class:`Policy` with ``n_genes``.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, NamedTuple

import jax.numpy as jnp

from jaxtransport import ctrnn
from jaxtransport.config import ConfigError
from jaxtransport.world.fastmath import lead_sum


class Policy(NamedTuple):
    name: str
    prepare: Callable[[Any, bool], Any]
    init: Callable[[Any, int, tuple], Any]
    act: Callable[..., tuple[Any, jnp.ndarray]]
    n_random: int = 0
    #: a controller's genes (theta is then a genotype of genes in [0, 1]); None: not evolvable
    n_genes: int | None = None


def _ctrnn_prepare(genotype, batched):
    g = jnp.asarray(genotype, jnp.float32)
    return ctrnn.expand(ctrnn.decode(g.T if batched else g), batched)


def _ctrnn_init(p, n_robots, batch_shape):
    return jnp.zeros((p.tau.shape[0], n_robots) + tuple(batch_shape), jnp.float32)


def _ctrnn_act(p, y, inputs, rand, dt):
    del rand
    return ctrnn.step_minor(p, y, inputs, dt)


#: The evolved controller: theta is a genotype (165,) of genes in [0, 1].
CTRNN = Policy("ctrnn", _ctrnn_prepare, _ctrnn_init, _ctrnn_act, n_genes=ctrnn.N_GENES)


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


# --- controllers: evolvable policies with a genotype layout ---------------------

#: the shipped controllers, by the name ``--controller`` takes
CONTROLLERS = ("ctrnn", "mlp", "linear")
#: genes in [0, 1] map linearly to weights and biases in [-RANGE, RANGE] (C; as the CTRNN's)
RANGE = ctrnn.WEIGHT_RANGE


def _lin(g):
    return -RANGE + 2 * RANGE * g


def _layout(x, batched):
    """A decoded leaf laid out against (N, T) arrays (as ``ctrnn.expand``)."""
    return jnp.expand_dims(x, -2) if batched else x[..., None, None]


def _dense(g, i, fan_in, fan_out, rest):
    """Weights (fan_in, fan_out, *rest) and biases (fan_out, *rest) from genes ``g[i:]``."""
    w = _lin(g[i:i + fan_in * fan_out]).reshape((fan_in, fan_out) + rest)
    i += fan_in * fan_out
    return w, _lin(g[i:i + fan_out]), i + fan_out


def _feed_forward(hidden: tuple[int, ...], name: str) -> Policy:
    """15 inputs -> tanh layers of ``hidden`` units -> 2 wheels (tanh), no state."""
    sizes = (ctrnn.N_SENSORS,) + hidden + (2,)
    genes = sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))

    def prepare(theta, batched):
        g = jnp.asarray(theta, jnp.float32)
        g = g.T if batched else g
        i, layers = 0, []
        for a, b in zip(sizes[:-1], sizes[1:]):
            w, bias, i = _dense(g, i, a, b, g.shape[1:])
            layers.append((_layout(w, batched), _layout(bias, batched)))
        return tuple(layers)

    def init(th, n_robots, batch_shape):
        return jnp.zeros(tuple(batch_shape), jnp.float32)

    def act(th, pstate, inputs, rand, dt):
        x = inputs  # (15, N, T)
        for w, b in th:
            x = jnp.tanh(lead_sum(w * x[:, None]) + b)
        return pstate, x

    return Policy(name, prepare, init, act, n_genes=genes)


def controller(name: str = "ctrnn", hidden: int | None = None) -> Policy:
    """The controller ``name`` with ``hidden`` hidden units (ctrnn: internal
    neurons, default 6, the paper's :data:`CTRNN`; mlp: one tanh layer,
    default 8; linear takes none), or a user's ``module:ATTRIBUTE`` (a
    :class:`Policy` with ``n_genes``; ``hidden`` not taken). The same
    arguments give the same object, so a compiled program is reused."""
    if name in REGISTERED:
        if hidden is not None:
            raise ConfigError(f"--hidden applies to the shipped controllers ({', '.join(CONTROLLERS)}), not {name}")
        return REGISTERED[name]
    if ":" in name:
        if hidden is not None:
            raise ConfigError(f"--hidden applies to the shipped controllers ({', '.join(CONTROLLERS)}), not {name}")
        return _user_controller(name)
    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)} or module:ATTRIBUTE")
    if name == "linear":
        if hidden is not None:
            raise ConfigError("the linear controller has no hidden units; drop --hidden")
        return _shipped("linear", 0)
    h = {"ctrnn": ctrnn.N_HIDDEN, "mlp": 8}[name] if hidden is None else int(hidden)
    if h < 1:
        raise ConfigError(f"--hidden must be >= 1, got {h}")
    return _shipped(name, h)


@functools.lru_cache(maxsize=None)
def _shipped(name: str, h: int) -> Policy:
    if name == "linear":
        return _feed_forward((), "linear")
    if name == "mlp":
        return _feed_forward((h,), f"mlp-{h}")
    if h == ctrnn.N_HIDDEN:
        return CTRNN

    def prepare(genotype, batched):
        g = jnp.asarray(genotype, jnp.float32)
        return ctrnn.expand(ctrnn.decode(g.T if batched else g, h), batched)

    return Policy(f"ctrnn-{h}", prepare, _ctrnn_init, _ctrnn_act, n_genes=ctrnn.n_genes(h))


#: controllers registered in this process by :func:`register` (by name)
REGISTERED: dict[str, Policy] = {}


def register(policy: Policy) -> Policy:
    """Make a user's controller (a :class:`Policy` with ``n_genes``) the
    controller named ``policy.name`` in this process: ``EvoConfig(controller=
    policy.name)`` evolves it (a notebook's own controller). A run directory
    records the name, so a later process that reads it registers it again (or
    names it as ``module:ATTRIBUTE``, which any process can import)."""
    if not isinstance(policy, Policy) or not policy.n_genes:
        raise ConfigError(f"{policy!r} is not a Policy with n_genes (an evolvable controller)")
    if policy.name in CONTROLLERS or ":" in policy.name:
        raise ConfigError(f"a registered controller needs its own name, not {policy.name!r}")
    REGISTERED[policy.name] = policy
    return policy


def _user_controller(spec: str) -> Policy:
    import importlib

    module, _, attr = spec.partition(":")
    try:
        policy = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise ConfigError(f"cannot load the controller {spec}: {e}") from None
    if not isinstance(policy, Policy) or not policy.n_genes:
        raise ConfigError(f"{spec} is not a Policy with n_genes (an evolvable controller)")
    return policy


def check_theta(policy: Policy, theta):
    """``theta`` for ``policy``: a controller's genotype checked (its gene
    count, finite genes in [0, 1]); other policies' as it is."""
    if policy.n_genes:
        return ctrnn.check_genotype(theta, policy.n_genes)
    return theta
