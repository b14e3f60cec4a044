"""jaxtransport: cooperative transport by e-puck groups with evolved CTRNNs
(Alkilabi, Narayan, Tuci, ANTS 2016) as batched JAX programs.

Importing the package changes nothing in the process. On a CPU, call
:func:`configure_cpu` before the first JAX computation to split batches of
trials across the cores (the ``jaxtransport`` command, the scripts, the
notebooks and the tests do); without it the package runs on JAX's one CPU
device, correct but slower.

* ``configure_cpu(K)`` sets ``--xla_force_host_platform_device_count=K``: the
  CPU shows up as K JAX devices, K = ``JAXTRANSPORT_CPU_DEVICES`` or else the
  number of cores this process may use (at most 16). Batches of trials are
  then split across them (``jaxtransport.parallel``), one compiled program
  per core. Measured on a 2-core CPU: XLA's own multi-threading inside one
  program gains little on these small kernels (one process pinned to one
  core: 32k env-steps/s; the same program on both cores: 37k), while two
  devices gave 1.75x on one evolutionary run's generation (2,000 trials: 17k
  -> 30k env-steps/s). A different K splits batches differently, which
  changes float rounding (not the model): set ``JAXTRANSPORT_CPU_DEVICES`` to
  reproduce a run made on another machine bit for bit (runs record the
  device count). ``JAXTRANSPORT_XLA_DEFAULTS=0`` makes it a no-op.

XLA's CPU fusion emitters stay on (XLA's default): with the batch-minor world
step they are faster at every batch size measured.

A long session that compiles many distinct programs (a notebook or script
running several evaluations, group sizes, evolutions) should call
:func:`release_compiled` between stages: XLA's CPU backend maps every
compiled program's code in ~550 memory regions, and a process may hold at
most ``vm.max_map_count`` (65,530 by default) of them; past ~100 programs
XLA's compiler crashes with a segmentation fault.
"""

from __future__ import annotations

import os as _os

MAX_CPU_DEVICES = 16


def _usable_cores() -> int:
    try:
        return len(_os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return _os.cpu_count() or 1


def _cpu_devices() -> int:
    raw = _os.environ.get("JAXTRANSPORT_CPU_DEVICES", "")
    if raw.strip():
        try:
            k = int(raw)
        except ValueError:
            k = 0
        if k < 1:
            raise ValueError(f"JAXTRANSPORT_CPU_DEVICES must be a positive integer, got {raw!r}")
        return k
    return max(1, min(_usable_cores(), MAX_CPU_DEVICES))


def configure_cpu(devices: int | None = None) -> int:
    """Expose the CPU as ``devices`` JAX devices (default: ``_cpu_devices()``).

    Must run before JAX starts its CPU backend (the first computation or
    ``jax.devices()``); afterwards it changes nothing and returns the device
    count JAX already has. A device count the user put in ``XLA_FLAGS`` is
    kept. Returns the number of CPU devices JAX will use."""
    import jax
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized():
        return len(jax.devices())
    if _os.environ.get("JAXTRANSPORT_XLA_DEFAULTS", "1") == "0":
        return 1
    flags = _os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return int(flags.split("xla_force_host_platform_device_count=")[1].split()[0])
    k = _cpu_devices() if devices is None else int(devices)
    if k < 1:
        raise ValueError(f"devices must be >= 1, got {k}")
    _os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={k}".strip()
    return k


def release_compiled() -> None:
    """Drop every compiled program this process holds (the evolution's
    generation programs, ``engine.release_programs``, and JAX's caches); the
    next call of each recompiles it. Results do not change."""
    import gc

    import jax

    from jaxtransport.evolution import engine

    engine.release_programs()
    jax.clear_caches()
    gc.collect()


__version__ = "0.14.0"
