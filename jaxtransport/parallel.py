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
#: ``SimConfig.unroll`` is None (auto). Measured with the batch-minor step on
#: a 2-core CPU (jax 0.10, 4 robots, one device, 3,000 trials): rolled 2.4 us
#: of physics per env-step, unrolled 2.7 us; unrolled programs also compile
#: slower.
UNROLL_MIN_TRIALS = 4096

#: Most trials one device runs at once in ``rollout.run_population``; a
#: larger population runs as a sequence of chunks of genotypes, each small
#: enough for its state to stay in the CPU caches. Measured on a 2-core CPU
#: (two devices, 4 robots, the bench's 20 runs x 100 genotypes x 12 trials,
#: 50 steps, batch-minor step): chunks of 1,500 per device 373k-386k
#: env-steps/s; 3,000: 295k-345k; 6,000: 307k; no chunks (12,000): 228k.
#: The limit is for 4 robots and shrinks in proportion for larger groups
#: (16 robots, 10 steps: 375 per device 45.5k, 750: 38.2k, 1,500: 40.5k).
CHUNK_TRIALS = 1500


def cpu_model() -> str:
    """The host CPU's model name (Linux ``/proc/cpuinfo``; else what
    :mod:`platform` reports), recorded beside results: XLA compiles for the
    CPU it runs on (its vector width, e.g. AVX-512 or not), so the float
    rounding of a trial, and through contacts its outcome, can differ between
    CPU models while each reproduces its own bits."""
    import platform

    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def n_devices() -> int:
    """Devices of this process (under ``jax.distributed`` each process splits
    its own batches over its own devices)."""
    return len(jax.local_devices())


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
    sharding = batch_sharding(axis)
    return jax.tree_util.tree_map(lambda x: jax.device_put(x, sharding), tree)


def batch_sharding(axis: int = 0) -> jax.sharding.NamedSharding:
    """``axis`` split across all devices, the other axes replicated."""
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(*([None] * axis), "batch"))


def constrain(x, axis: int = 0):
    """Inside ``jit``: ask for ``axis`` of ``x`` to be split across the
    devices when it divides evenly (for arrays made inside the program, which
    the placement of its inputs does not reach); otherwise ``x`` as is."""
    if not splits(x.shape[axis]):
        return x
    return jax.lax.with_sharding_constraint(x, batch_sharding(axis))


def trials_per_device(total: int) -> int:
    """Trials one device runs when a batch of ``total`` is split (if it can be)."""
    return total // n_devices() if splits(total) else total


def chunks(genotypes: int, trials_per_genotype: int, robots: int = 4) -> int:
    """How many sequential chunks ``genotypes`` (each with
    ``trials_per_genotype`` trials, all vmapped copies included) run in: the
    fewest that divide ``genotypes`` evenly and keep one device's share of a
    chunk at most ``CHUNK_TRIALS`` trials, or one genotype per chunk when
    even that is more (1: no chunking)."""
    per_device = trials_per_device(genotypes * trials_per_genotype)
    limit = max(1, CHUNK_TRIALS * 4 // max(robots, 4))  # the state per trial grows with the robots
    need = -(-per_device // limit)
    if need <= 1:
        return 1
    return next(d for d in range(min(need, genotypes), genotypes + 1) if genotypes % d == 0)


def population_plan(cfg, genotypes: int, trials_per_genotype: int):
    """What ``rollout.run_population`` does with ``genotypes`` x
    ``trials_per_genotype`` trials (all vmapped copies included): the number
    of sequential chunks and ``cfg`` with the solver loop chosen for one chunk."""
    n = chunks(genotypes, trials_per_genotype, cfg.n_robots)
    return n, resolve_unroll(cfg, genotypes // n * trials_per_genotype)


def resolve_unroll(cfg, trials: int):
    """``cfg`` with ``unroll`` decided when it is None (auto), for a compiled
    call of ``trials`` trials in all (split across devices when possible)."""
    if cfg.unroll is not None:
        return cfg
    return cfg.replace(unroll=trials_per_device(trials) >= UNROLL_MIN_TRIALS)
