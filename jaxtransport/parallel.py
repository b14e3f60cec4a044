"""Splitting batches of independent trials across the visible devices.

On a CPU, importing jaxtransport exposes one JAX device per core (see
``jaxtransport/__init__``); on a GPU machine, each GPU is a device. A batch
axis whose length divides evenly by the device count is placed across all
devices, and ``jax.jit`` then runs one shard of the (independent) trials on
each, with no communication inside the rollout. Anything that does not
divide evenly stays on one device. The model never depends on the split; the
float rounding of a trial can (a different per-device batch is a different
compiled program), and contacts can amplify it, so runs record the device
count (see ``jaxtransport/__init__``).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

#: Trials per device from which the solver passes are unrolled when
#: ``SimConfig.unroll`` is None (auto). Measured on a 2-core CPU (jax 0.10, 4
#: robots, one device): unrolled vs rolled 32.5k vs 37.2k env-steps/s at 2,400
#: trials, 34.1k vs 33.2k at 3,600, 42.0k vs 35.0k at 4,800, 41.9k vs 30.9k at
#: 24,000; unrolled programs also compile 1.5-4x slower.
UNROLL_MIN_TRIALS = 4096

#: Most trials one device runs at once in ``rollout.run_population``; a
#: larger population runs as a sequence of chunks of genotypes, each small
#: enough for its state to stay in the CPU caches. Measured on a 2-core CPU
#: (two devices, 4 robots, the bench's 20 runs x 100 genotypes x 12 trials,
#: 50 steps): no chunks (12,000 trials per device, unrolled) 48.9k
#: env-steps/s; chunks of 3,000 per device 59.9k-63.6k; 2,400: 61.5k; 1,200:
#: 36.6k-36.9k.
CHUNK_TRIALS = 1500


def n_devices() -> int:
    return len(jax.devices())


def splits(length: int) -> bool:
    """Whether an axis of ``length`` is split across the devices."""
    n = n_devices()
    return n > 1 and length % n == 0


def shard(tree: Any, axis: int = 0) -> Any:
    """Place ``axis`` of every leaf of ``tree`` across all devices when that
    axis divides evenly by the device count; otherwise return ``tree`` as is.
    Traced values (inside ``jit``) are returned as is: there the caller
    places the inputs of the outer program."""
    leaves = jax.tree_util.tree_leaves(tree)
    if not leaves or not all(np.ndim(x) > axis for x in leaves):
        return tree
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        return tree
    length = leaves[0].shape[axis]
    if any(x.shape[axis] != length for x in leaves) or not splits(length):
        return tree
    mesh = jax.sharding.Mesh(np.array(jax.devices()), ("batch",))

    def place(x):
        spec = jax.sharding.PartitionSpec(*([None] * axis), "batch")
        return jax.device_put(x, jax.sharding.NamedSharding(mesh, spec))

    return jax.tree_util.tree_map(place, tree)


def trials_per_device(total: int) -> int:
    """Trials one device runs when a batch of ``total`` is split (if it can be)."""
    return total // n_devices() if splits(total) else total


def chunks(genotypes: int, trials_per_genotype: int) -> int:
    """How many sequential chunks ``genotypes`` (each with
    ``trials_per_genotype`` trials, all vmapped copies included) run in: the
    fewest that divide ``genotypes`` evenly and keep one device's share of a
    chunk at most ``CHUNK_TRIALS`` trials, or one genotype per chunk when
    even that is more (1: no chunking)."""
    per_device = trials_per_device(genotypes * trials_per_genotype)
    need = -(-per_device // CHUNK_TRIALS)
    if need <= 1:
        return 1
    return next(d for d in range(min(need, genotypes), genotypes + 1) if genotypes % d == 0)


def population_plan(cfg, genotypes: int, trials_per_genotype: int):
    """What ``rollout.run_population`` does with ``genotypes`` x
    ``trials_per_genotype`` trials (all vmapped copies included): the number
    of sequential chunks and ``cfg`` with the solver loop chosen for one chunk."""
    n = chunks(genotypes, trials_per_genotype)
    return n, resolve_unroll(cfg, genotypes // n * trials_per_genotype)


def resolve_unroll(cfg, trials: int):
    """``cfg`` with ``unroll`` decided when it is None (auto), for a compiled
    call of ``trials`` trials in all (split across devices when possible)."""
    if cfg.unroll is not None:
        return cfg
    return cfg.replace(unroll=trials_per_device(trials) >= UNROLL_MIN_TRIALS)
