"""jaxtransport: cooperative transport by e-puck groups with evolved CTRNNs
(Alkilabi, Narayan, Tuci, ANTS 2016) as batched JAX programs.

Importing the package sets one XLA:CPU option unless the user already chose
it (it must be set before JAX starts its CPU backend, so import jaxtransport
before running any JAX computation; ``JAXTRANSPORT_XLA_DEFAULTS=0`` leaves
XLA_FLAGS untouched). XLA's CPU fusion emitters stay on (XLA's default): with
the batch-minor world step they are faster at every batch size measured
(jaxtransport 0.3 turned them off for its per-trial layout).

* ``--xla_force_host_platform_device_count=K``: the CPU shows up as K JAX
  devices, K = ``JAXTRANSPORT_CPU_DEVICES`` or else the number of cores this
  process may use (at most 16). Batches of trials are then split across them
  (``jaxtransport.parallel``), one compiled program per core. Measured on a
  2-core CPU: XLA's own multi-threading inside one program gains little on
  these small kernels (one process pinned to one core: 32k env-steps/s; the
  same program on both cores: 37k), while two devices gave 1.75x on one
  evolutionary run's generation (2,000 trials: 17k -> 30k env-steps/s).
  A different K splits batches differently, which changes float rounding
  (not the model): set ``JAXTRANSPORT_CPU_DEVICES`` to reproduce a run made
  on another machine bit for bit (runs record the device count).
"""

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


if _os.environ.get("JAXTRANSPORT_XLA_DEFAULTS", "1") != "0":
    _flags = _os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in _flags:
        _flags = f"{_flags} --xla_force_host_platform_device_count={_cpu_devices()}"
    _os.environ["XLA_FLAGS"] = _flags

__version__ = "0.4.0"
