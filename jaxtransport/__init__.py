"""jaxtransport: cooperative transport by e-puck groups with evolved CTRNNs
(Alkilabi, Narayan, Tuci, ANTS 2016) as batched JAX programs.

Importing the package sets one XLA:CPU option unless the user already chose
it: ``--xla_cpu_use_fusion_emitters=false``. Measured on a 2-core CPU with jax
0.10 (``jaxtransport bench``-style workloads, 4 robots): with XLA's new fusion
emitters, batches below ~2048 trials ran ~6x slower (4.3k vs 26.8k env-steps/s
at 160 trials) and compiled ~2x slower; at 24,000 trials both run at the same
speed. The option must be set before JAX starts its CPU backend, so import
jaxtransport before running any JAX computation. Set
``JAXTRANSPORT_XLA_DEFAULTS=0`` to leave XLA_FLAGS untouched.
"""

import os as _os

CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"

if _os.environ.get("JAXTRANSPORT_XLA_DEFAULTS", "1") != "0":
    _flags = _os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_use_fusion_emitters" not in _flags:
        _os.environ["XLA_FLAGS"] = f"{_flags} {CPU_FLAG}".strip()

__version__ = "0.2.0"
