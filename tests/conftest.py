import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

import jaxtransport  # noqa: E402

jaxtransport.configure_cpu()  # one CPU device per core, as the command line uses

jax.config.update("jax_platforms", "cpu")

import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop every compiled program after each test module.

    XLA's CPU backend maps each compiled program's code into memory in ~550
    separate regions (measured for one rollout program), and a process may
    hold at most vm.max_map_count (65,530 by default) of them: the whole suite
    in one process compiles a few hundred programs and crashed XLA's compiler
    with a segmentation fault at the ~107th test. Clearing the caches between
    modules keeps the count to one module's programs."""
    yield
    jaxtransport.release_compiled()
