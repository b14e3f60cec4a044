"""jaxtransport/__init__.py: configure_cpu sets one device per core unless told, in a fresh process."""

import json
import os
import subprocess
import sys

import pytest


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

def _python(code: str, **env_changes) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXTRANSPORT_CPU_DEVICES")}
    env.update(env_changes)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True)

DEVICES = ("import jaxtransport, jax, json; k = jaxtransport.configure_cpu(); "
           "print(json.dumps([len(jax.devices()), jaxtransport._usable_cores(), k]))")

IMPORT_ONLY = "import jaxtransport.cli, jaxtransport.io.rundir, jax, json; print(len(jax.devices()))"

LATE = "import jax, jaxtransport, json; n = len(jax.devices()); print(json.dumps([n, jaxtransport.configure_cpu(4)]))"

@pytest.mark.slow
def test_configure_cpu_sets_one_device_per_core_unless_told():
    n, cores, k = json.loads(_python(DEVICES).stdout)
    assert n == k == min(cores, 16)
    assert json.loads(_python(DEVICES, JAXTRANSPORT_CPU_DEVICES="3").stdout)[0] == 3
    # the user's own XLA_FLAGS and the opt-out win
    assert json.loads(_python(DEVICES, XLA_FLAGS="--xla_force_host_platform_device_count=1",
                              JAXTRANSPORT_CPU_DEVICES="3").stdout)[0] == 1
    assert json.loads(_python(DEVICES, JAXTRANSPORT_XLA_DEFAULTS="0", JAXTRANSPORT_CPU_DEVICES="3").stdout)[0] == 1
    bad = _python(DEVICES, JAXTRANSPORT_CPU_DEVICES="zero")
    assert bad.returncode != 0 and "JAXTRANSPORT_CPU_DEVICES must be a positive integer" in bad.stderr
    # importing changes nothing; after JAX started, configure_cpu reports what JAX has
    assert _python(IMPORT_ONLY, JAXTRANSPORT_CPU_DEVICES="3").stdout.strip() == "1"
    assert json.loads(_python(LATE).stdout) == [1, 1]
