import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

import jaxtransport  # noqa: E402

jaxtransport.configure_cpu()  # one CPU device per core, as the command line uses

jax.config.update("jax_platforms", "cpu")

# A persistent compilation cache for the suite: the test modules compile the
# same rollout programs again after each module drops its programs (below),
# and compiling is most of the suite's time on a small CPU; reloading a
# compiled program from disk is the same program (the same bits). Set
# JAXTRANSPORT_TEST_CACHE to another folder, or to "" to compile everything.
_CACHE = os.environ.get("JAXTRANSPORT_TEST_CACHE",
                        os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), ".pytest_cache", "jax"))
if _CACHE:
    jax.config.update("jax_compilation_cache_dir", _CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    # and for the processes the tests start (the CLI in a subprocess, several processes)
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _CACHE)
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.2")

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
