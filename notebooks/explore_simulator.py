# %% [markdown]
# # Exploring the jaxtransport simulator
#
# A jupytext "percent" notebook (open it in Jupyter with jupytext, or run it as
# a script). It uses only the package: one batch of trials with random CTRNN
# genotypes, a trajectory plot, the sensor readings of one robot, and a few
# calibration checks. `NB_STEPS` keeps it small when the tests execute it.

# %%
import os

import jax
import numpy as np

import jaxtransport

jaxtransport.configure_cpu()  # one JAX device per CPU core; before any JAX computation

from jaxtransport import ctrnn, policies, scenarios
from jaxtransport.analysis import calibration
from jaxtransport.config import SimConfig, default_params
from jaxtransport.viz.plots import trajectory
from jaxtransport.rollout import run_batch
from jaxtransport.sensors import INPUT_NAMES

STEPS = int(os.environ.get("NB_STEPS", "300"))
OUT = os.environ.get("NB_OUT", ".")

# %% A batch of evolution-start trials with random genotypes
cfg = SimConfig(n_robots=4)
params = default_params()
keys = jax.random.split(jax.random.key(0), 8)
bodies = jax.vmap(lambda k: scenarios.evolution_start(k, params, cfg))(keys)
genotype = jax.random.uniform(jax.random.key(1), (ctrnn.N_GENES,))
final, trace = run_batch(keys, bodies, genotype, params, cfg, policies.CTRNN, STEPS, record=True)
disp = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
print("object displacement per trial (m):", np.round(disp, 3))

# %% Trajectory of the first trial
trajectory(trace, params, os.path.join(OUT, "trajectory.png"))

# %% What robot 1 sensed in the last step
last = np.asarray(trace.inputs[0, -1, 0])
for name, value in zip(INPUT_NAMES, last):
    print(f"{name:>10s} {value:.3f}")

# %% Two calibration checks (the full set: `jaxtransport calibrate`)
for check in calibration.check_optic_flow(SimConfig()):
    print(check.name, round(check.measured, 3), check.required, check.passed)
