"""Counter-based random numbers for the hot path: one call per step per batch.

Every trial carries a seed of two uint32 words (:func:`trial_seeds`, drawn
once from its ``jax.random`` key). The uniform numbers of step ``t`` are a
hash of (seed, counter), the counter numbering the ``K x N`` numbers of that
step: ``c = t * K * N + slot``. The hash is two rounds of ``lowbias32``
(C. Wellons' 32-bit integer hash, a bijection with low bias), keyed with one
seed word each:

    x = lowbias32(c ^ seed0);  x = lowbias32(x ^ seed1)

and the top 23 bits become a float in [-1, 1). Everything is elementwise
integer arithmetic over arrays whose last axis is the trial batch, so XLA
vectorises it; ``jax.random``'s threefry (20 rounds per 64 bits, one call per
trial under vmap) measured 1.6 us per env-step on the 2-core CPU. A trial's
numbers depend only on its own seed and the step, never on its batch, its
position in it or the device it runs on: the same seed gives the same bits.
This is noise for sensors and motors, not cryptography.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def trial_seeds(keys: jax.Array) -> jnp.ndarray:
    """(2, T) uint32 seeds from T ``jax.random`` keys (typed or raw uint32)."""
    if not jnp.issubdtype(keys.dtype, jax.dtypes.prng_key):
        keys = jax.random.wrap_key_data(keys)
    return jax.vmap(lambda k: jax.random.bits(k, (2,), jnp.uint32))(keys).T


def lowbias32(x: jnp.ndarray) -> jnp.ndarray:
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x7FEB352D)
    x = x ^ (x >> 15)
    x = x * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def uniform(seeds: jnp.ndarray, step, lead: tuple[int, ...]) -> jnp.ndarray:
    """Uniform numbers in [-1, 1) of shape ``lead + B`` for control step
    ``step``; ``seeds`` is (2, *B) uint32."""
    size = int(np.prod(lead))
    slot = jnp.arange(size, dtype=jnp.uint32).reshape(lead + (1,) * (seeds.ndim - 1))
    c = jnp.asarray(step).astype(jnp.uint32) * jnp.uint32(size) + slot
    x = lowbias32(c ^ seeds[0])
    x = lowbias32(x ^ seeds[1])
    f = jax.lax.bitcast_convert_type((x >> 9) | jnp.uint32(0x3F800000), jnp.float32)  # [1, 2)
    return 2.0 * f - 3.0
