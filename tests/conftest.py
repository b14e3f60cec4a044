import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

import jaxtransport  # noqa: E402

jaxtransport.configure_cpu()  # one CPU device per core, as the command line uses

jax.config.update("jax_platforms", "cpu")
