import atexit
import os
import shutil
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# XLA's persistent compilation cache, fresh for each test session (and the
# subprocesses its tests start, which inherit the variable): the command-line
# tests build new jitted closures for every command, and the module fixture
# below drops every compiled program, so the same programs are compiled again
# and again; from this cache a repeat costs its tracing and lowering alone
# (an evaluation program: 22-24 s compiled, ~10 s from the cache, measured on
# the 2-core development CPU). The compiled code is the same, so are results.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="jaxtransport-test-xla-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)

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
