# %% [markdown]
# # A transport study with jaxtransport
#
# The paper's pipeline in one notebook, using only the package: watch the
# packaged champion, evolve controllers, select the champion, evaluate it on
# the Fig. 2a grid, and run the single-robot behaviour tests (Fig. 2b, Table 1).
#
# This is a jupytext "percent" script: open it in Jupyter with jupytext, or run
# it with `python notebooks/transport_study.py`. The environment variables
# `NB_SMALL=1` (tiny sizes, as the test suite runs it) and `NB_OUT` (where
# figures go) keep it short; the defaults take several minutes on a laptop CPU.
# A 10-generation evolution only learns to reach the object; see the README
# for what longer runs give.

# %%
import os

import numpy as np

import jaxtransport

jaxtransport.configure_cpu()  # one JAX device per CPU core; before any JAX computation

from jaxtransport.analysis import behaviour, champion, grid, recording
from jaxtransport.evolution.engine import PRESETS
from jaxtransport.io.driver import evolve
from jaxtransport.io.rundir import load_stats
from jaxtransport.io.champion import select_champion
from jaxtransport.io.controllers import packaged_champion
from jaxtransport.viz import plots, render

SMALL = os.environ.get("NB_SMALL", "0") == "1"
OUT = os.environ.get("NB_OUT", "notebook-out")
os.makedirs(OUT, exist_ok=True)
STEPS = int(os.environ.get("NB_STEPS", "30" if SMALL else "1384"))

# %% [markdown]
# ## 0. The packaged champion
# The package ships the champion of the project's long evolutions (the run
# directory it names under `results/`, RESULTS.md): genotype, provenance and
# its Fig. 2a rates. Here three robots and the 30 cm / 450 g object; the same
# trial is `jaxtransport render --groups 3`.

# %%
shipped = packaged_champion()
prov = shipped["provenance"]
print(f"packaged champion: {prov['run_dir']} run {shipped['run']}, generation {shipped['generation']} "
      f"(of {prov['generations_run']}); Fig. 2a {shipped['fig2a']['successes']}/{shipped['fig2a']['of']} trials")
rc0 = recording.RenderConfig(n_robots=3, steps=STEPS, seed=0)
params0, final0, trace0 = recording.record_trial(np.asarray(shipped["genotype"], np.float32), rc0)
render.save_png(trace0, params0, rc0, os.path.join(OUT, "champion.png"))
print(f"packaged champion, 3 robots: object displacement {np.linalg.norm(final0.bodies.obj_pos - final0.obj_start):.3f} m "
      f"in {int(final0.steps) * float(params0.dt):.0f} s")

# %% [markdown]
# ## 1. Evolve controllers (the paper's GA, quick preset)
# `evolve` writes a run directory: config.json, stats.csv, best_genotypes.npy,
# checkpoint.npz, fitness.png, summary.json. The same job is
# `jaxtransport evolve`.

# %%
cfg = PRESETS["quick"]
if SMALL:
    cfg = cfg.replace(generations=2, population=8, n_elite=2, n_parents=6, trials=2, steps=20)
run_dir = os.path.join(OUT, "run")
if os.path.exists(os.path.join(run_dir, "summary.json")):
    print(f"{run_dir} exists: reusing it")
else:
    summary = evolve(run_dir, cfg, progress=not SMALL, overwrite=True)
stats = load_stats(run_dir)
print("best fitness per generation:", np.round(stats[0, :, 0], 3))

# %% [markdown]
# ## 2. Champion: re-evaluate each generation's best genotype
# The paper re-evaluates generations 1000-3000; a short run re-evaluates all
# of its generations (`jaxtransport champion`).

# %%
cc = champion.ChampionConfig(groups=(3, 4) if SMALL else (3, 4, 5, 6), trials=2 if SMALL else 8, steps=STEPS)
champ = select_champion(run_dir, cc, overwrite=True)
print(f"champion: run {champ['run']}, generation {champ['generation']}, score {champ['score']:.2f}")
genotype = np.asarray(champ["genotype"], np.float32)

# %% [markdown]
# ## 3. Watch one trial
# Four robots in front of the long sides of the 30 cm / 600 g object
# (`jaxtransport render`): trajectory with the IR and optic-flow readings of
# robot 0, and an animation.

# %%
rc = recording.RenderConfig(n_robots=4, steps=STEPS, seed=0)
params, final, trace = recording.record_trial(genotype, rc)
render.save_png(trace, params, rc, os.path.join(OUT, "render.png"))
render.save_gif(trace, params, rc, os.path.join(OUT, "render.gif"), frames=10 if SMALL else 90)
print(f"object displacement: {np.linalg.norm(final.bodies.obj_pos - final.obj_start):.3f} m")

# %% [markdown]
# ## 4. The Fig. 2a grid
# Group sizes x object lengths x masses, half the trials at the long sides,
# half at the short sides (`jaxtransport evaluate`).

# %%
results = grid.evaluate_grid(genotype, groups=(3, 4) if SMALL else (3, 4, 5, 6),
                             trials=2 if SMALL else 10, steps=STEPS)
for r in results:
    lo, hi = r.ci
    print(f"{r.condition.label:<28} {r.successes}/{r.trials}  [{100 * lo:.0f}, {100 * hi:.0f}] %  "
          f"detachments {r.detachments:.2f}")
plots.fig2a(results, os.path.join(OUT, "fig2a.png"))

# %% [markdown]
# ## 5. Behaviour: single robot (Fig. 2b) and static vs non-static (Table 1)

# %%
tests = behaviour.single_robot_tests(genotype, trials=2 if SMALL else 10, steps=40 if SMALL else 462)
for row in behaviour.summarize(tests):
    print(f"{row['test']:<11} {row['object']:<14} repositioning {row['repositioning_mean']:.2f} per trial, "
          f"first long side {row['first_long_side_mean']:.2f}")
plots.fig2b(tests, os.path.join(OUT, "fig2b.png"))
