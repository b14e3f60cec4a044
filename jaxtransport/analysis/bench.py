"""The evolution workload, timed after compilation (``jaxtransport bench``).

By default one generation of the paper's whole experiment: 20 runs x 100
random genotypes x 12 trials of 900 steps = 24,000 trials in one call. One
env-step is one 0.13 s control step of one whole trial (all its robots,
sensors, controllers and physics substeps). :func:`stage_profile` splits an
env-step into its stages (physics, sensors, random numbers, CTRNN, GA).
"""

from __future__ import annotations

import resource
import time

import jax
import jax.numpy as jnp

from jaxtransport import ctrnn, parallel, policies, scenarios
from jaxtransport.config import SimConfig, default_params
from jaxtransport.evolution.engine import shard_population
from jaxtransport.rollout import run_population


def run_bench(runs=20, robots=4, genotypes=100, trials=12, steps=900, seed=0, sim: SimConfig | None = None) -> dict:
    sim = (sim or SimConfig()).replace(n_robots=robots, walls=False)
    params = default_params()
    key = jax.random.key(seed)
    k_t, k_g = jax.random.split(key)
    tkeys = jax.random.split(k_t, runs * trials).reshape(runs, trials)
    bodies = jax.vmap(jax.vmap(lambda k: scenarios.evolution_start(k, params, sim)))(tkeys)
    genos = jax.random.uniform(k_g, (runs, genotypes, ctrnn.N_GENES))
    # across the devices (one per CPU core by default), as the evolution does
    genos = shard_population(genos)
    if parallel.splits(runs):
        tkeys, bodies = parallel.shard((tkeys, bodies))
    # what run_population will do: chunks of genotypes, the loop per chunk
    n_chunks, chunk_sim = parallel.population_plan(sim, genotypes, trials * runs)
    chunk_trials = runs * genotypes * trials // n_chunks
    unrolled = chunk_sim.unroll

    def workload(tkeys, bodies, genos, params):
        one_run = lambda k, b, g: run_population(k, b, g, params, sim, policies.CTRNN, steps, share=runs)  # noqa: E731
        final = jax.vmap(one_run)(tkeys, bodies, genos)
        return jnp.linalg.norm(final.bodies.obj_pos - final.obj_start, axis=-1)

    t0 = time.time()
    compiled = jax.jit(workload).lower(tkeys, bodies, genos, params).compile()
    compile_s = time.time() - t0
    jax.block_until_ready(compiled(tkeys, bodies, genos, params))  # warm-up
    t0 = time.time()
    jax.block_until_ready(compiled(tkeys, bodies, genos, params))
    run_s = time.time() - t0
    n_trials = runs * genotypes * trials
    env_steps = n_trials * steps
    flops = None
    try:
        ca = compiled.cost_analysis()
        ca = ca[0] if isinstance(ca, (list, tuple)) else ca
        if ca and "flops" in ca:
            # XLA counts a while-loop body once; scale by the control steps.
            # A split batch is costed per device program (its shard of trials),
            # and a chunked one once per chunk (a loop body).
            flops = float(ca["flops"]) / parallel.trials_per_device(chunk_trials)
    except Exception:  # cost analysis is optional per backend
        flops = None
    peak_device = None
    try:
        stats = jax.devices()[0].memory_stats() or {}
        peak_device = stats.get("peak_bytes_in_use")
    except Exception:
        peak_device = None
    dev = jax.devices()[0]
    return {
        "runs": runs,
        "robots": robots,
        "genotypes": genotypes,
        "trials": trials,
        "steps": steps,
        "trials_per_call": n_trials,
        "env_steps": env_steps,
        "env_steps_per_second": round(env_steps / run_s, 1),
        "seconds_per_generation": round(run_s, 3),
        "compile_seconds": round(compile_s, 3),
        "backend": jax.default_backend(),
        "device": getattr(dev, "device_kind", str(dev)),
        "cpu": parallel.cpu_model(),
        "n_devices": len(jax.devices()),
        "trials_per_device": parallel.trials_per_device(n_trials),
        "chunks": n_chunks,
        "unrolled": unrolled,
        "xla_flops_per_env_step": flops,
        "peak_device_bytes": peak_device,
        "peak_host_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "substeps": sim.substeps,
        "iterations": sim.iterations,
        "friction_grid": [sim.friction_nx, sim.friction_ny],
    }


def run_eval_bench(trials=10, groups=(3, 4, 5, 6), steps=1384, seed=0, record_events=True) -> dict:
    """The evaluation workload (``jaxtransport bench --workload evaluate``):
    one random genotype on the Fig. 2a grid (``groups`` x 2 lengths x 2
    masses, ``trials`` each), timed on a second call, after the first has
    compiled every group size's program."""
    from jaxtransport.analysis.grid import evaluate_grid, fig2a_conditions

    g = jax.random.uniform(jax.random.key(seed), (ctrnn.N_GENES,))
    kw = dict(groups=groups, trials=trials, seed=seed, steps=steps, record_events=record_events)
    t0 = time.time()
    evaluate_grid(g, **kw)
    first = time.time() - t0
    t0 = time.time()
    evaluate_grid(g, **kw)
    run_s = time.time() - t0
    n_trials = len(fig2a_conditions(groups)) * trials
    dev = jax.devices()[0]
    return {
        "workload": "evaluate",
        "groups": list(groups),
        "conditions": len(fig2a_conditions(groups)),
        "trials_per_condition": trials,
        "steps": steps,
        "events_recorded": record_events,
        "env_steps": n_trials * steps,
        "seconds": round(run_s, 3),
        "env_steps_per_second": round(n_trials * steps / run_s, 1),
        "compile_seconds": round(max(first - run_s, 0.0), 3),
        "backend": jax.default_backend(),
        "device": getattr(dev, "device_kind", str(dev)),
        "cpu": parallel.cpu_model(),
        "n_devices": len(jax.devices()),
        "peak_host_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }


def stage_profile(robots: int = 4, trials: int = 3000, steps: int = 20, sim: SimConfig | None = None,
                  seed: int = 0) -> dict:
    """Where the time of one env-step goes: each stage of the control step
    timed alone on ``trials`` trials on one device (batch-minor, as in the
    rollout), in ns per env-step, plus the GA's breeding step per genotype.

    Stages: ``physics`` (the substeps of one control step), ``sensors`` (the
    15 inputs), ``random`` (the step's noise), ``ctrnn`` (one network step),
    ``rollout_total`` (the whole control step as the rollout runs it; the
    difference to the sum is the loop's own work: freezing finished trials,
    optic flow, motor noise). ``ga_ns_per_genotype``: one breeding step of a
    100-genotype population, per genotype."""
    from jaxtransport import noise, sensors
    from jaxtransport.ctrnn import step_minor
    from jaxtransport.evolution.ga import GAParams, next_generation
    from jaxtransport.rollout import simulate
    from jaxtransport.world.bodies import to_world
    from jaxtransport.world.step import control_step

    sim = (sim or SimConfig()).replace(n_robots=robots, walls=False)
    sim = parallel.resolve_unroll(sim, trials)
    params = default_params()
    dev = jax.devices()[0]
    key = jax.random.key(seed)
    keys = jax.random.split(key, trials)
    bodies = jax.vmap(lambda k: scenarios.evolution_start(k, params, sim))(keys)
    w0 = jax.device_put(to_world(bodies, sim), dev)
    seeds = jax.device_put(noise.trial_seeds(keys), dev)
    th = policies.CTRNN.prepare(jax.random.uniform(jax.random.key(seed + 1), (trials, ctrnn.N_GENES)), True)
    th = jax.device_put(th, dev)
    n = robots

    def timed(fn, *args):
        f = jax.jit(fn)
        jax.block_until_ready(f(*args))
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        return (time.perf_counter() - t0) / (steps * trials) * 1e9

    cl = jnp.full((n, trials), 0.8 * float(params.v_max))
    cr = jnp.full((n, trials), 0.9 * float(params.v_max))
    zero = jnp.zeros((n, trials))

    def physics(w):
        return jax.lax.fori_loop(0, steps, lambda i, w: control_step(w, cl, cr, params, sim), w).ox

    def sense(w):
        u = jnp.zeros((sensors.N_NOISE, n, trials))
        body = lambda i, acc: acc + sensors.observe(w.replace(rth=w.rth + 0.01 * i), zero, zero, u, params, sim)  # noqa: E731
        return jax.lax.fori_loop(0, steps, body, jnp.zeros((sensors.N_INPUTS, n, trials)))

    def rand(s):
        body = lambda i, acc: acc + noise.uniform(s, i, (sensors.N_NOISE + 2, n))  # noqa: E731
        return jax.lax.fori_loop(0, steps, body, jnp.zeros((sensors.N_NOISE + 2, n, trials)))

    x = jnp.full((sensors.N_INPUTS, n, trials), 0.3)

    def net(y):
        return jax.lax.fori_loop(0, steps, lambda i, y: step_minor(th, y, x + 1e-3 * y[:1], params.dt)[0], y)

    def whole(w):
        return simulate(seeds, w, th, params, sim, policies.CTRNN, steps)[0].ox

    out = {
        "stage_trials": trials,
        "physics": timed(physics, w0),
        "sensors": timed(sense, w0),
        "random": timed(rand, seeds),
        "ctrnn": timed(net, jnp.zeros((ctrnn.N_HIDDEN, n, trials))),
        "rollout_total": timed(whole, w0),
    }
    pop = jax.random.uniform(key, (100, ctrnn.N_GENES))
    fit = jax.random.uniform(jax.random.key(seed + 2), (100,))
    ga = jax.jit(lambda k, p, f: next_generation(k, p, f, GAParams()))
    jax.block_until_ready(ga(key, pop, fit))
    t0 = time.perf_counter()
    for i in range(20):
        pop = ga(jax.random.fold_in(key, i), pop, fit)
    jax.block_until_ready(pop)
    out["ga_ns_per_genotype"] = (time.perf_counter() - t0) / (20 * 100) * 1e9
    return {k: (round(v, 1) if isinstance(v, float) else v) for k, v in out.items()}


def chunk_trials(r: dict) -> int:
    """Trials one device runs at once in the workload ``r`` (a
    :func:`run_bench` result): its share of one chunk of genotypes."""
    return max(1, r["trials_per_device"] // r["chunks"])


def outside_step(r: dict, stages: dict) -> float:
    """ns per env-step that the workload ``r`` spends outside the control
    step: the bench figure per device (the devices run side by side) minus
    ``stages["rollout_total"]`` (:func:`stage_profile` at the same trials per
    device). It holds the generation loop, fitness, chunking, transfers and
    whatever the devices cost each other when they run together (shared
    caches and memory); so that the split adds up to the bench figure."""
    split = r["n_devices"] if r["trials_per_device"] < r["trials_per_call"] else 1
    return round(1e9 * split / r["env_steps_per_second"] - stages["rollout_total"], 1)


def profiled(r: dict, robots: int, steps: int = 20, trials: int | None = None) -> dict:
    """:func:`stage_profile` of the workload ``r`` at its own chunk of trials
    per device (or ``trials``), with the ``outside_step`` row."""
    st = stage_profile(robots=robots, trials=trials or chunk_trials(r), steps=steps)
    return {**st, "outside_step": outside_step(r, st)}


#: the workloads of ``jaxtransport bench --markdown`` (docs/performance.md):
#: (name, run_bench arguments); steps are cut to 100 per trial (fewer for
#: the large groups), which the per-step rate does not depend on (the step
#: is the same at every step)
PERFORMANCE_WORKLOADS = (
    ("paper batch, 4 robots (one generation of 20 runs x 100 genotypes x 12 trials)",
     dict(runs=20, robots=4, genotypes=100, trials=12, steps=100)),
    ("one run, 4 robots (100 genotypes x 12 trials: the quick preset's generation)",
     dict(runs=1, robots=4, genotypes=100, trials=12, steps=100)),
    ("paper batch, 16 robots (20 runs x 100 genotypes x 12 trials)",
     dict(runs=20, robots=16, genotypes=100, trials=12, steps=20)),
    ("one run, 64 robots (100 genotypes x 12 trials)",
     dict(runs=1, robots=64, genotypes=100, trials=12, steps=10)),
)

#: the stages of the per-stage split, in the order the tables list them
STAGES = ("physics", "sensors", "random", "ctrnn", "rollout_total", "outside_step")
STAGE_NAMES = {"physics": "physics (the substeps)", "sensors": "sensors (15 inputs)", "random": "random numbers",
               "ctrnn": "controller (one CTRNN step)", "rollout_total": "the whole control step, as the rollout runs it",
               "outside_step": "outside the step (loop, fitness, chunks, devices together)"}


def performance_markdown(command: str = "jaxtransport bench --markdown docs/performance.md", log=None,
                         workloads=PERFORMANCE_WORKLOADS, eval_trials: int = 10, eval_groups=(3, 4, 5, 6),
                         stage_steps: int = 20) -> tuple[str, list[dict]]:
    """docs/performance.md: each workload of :data:`PERFORMANCE_WORKLOADS`
    timed by :func:`run_bench` with its per-stage split (:func:`profiled`),
    the Fig. 2a grid by :func:`run_eval_bench`, as one markdown page with the
    date, CPU model, device count and versions. Returns ``(text, rows)``;
    ``log`` gets a line per finished workload."""
    import datetime

    from jaxtransport import __version__

    rows = []
    for name, kw in workloads:
        r = run_bench(**kw)
        r["stages_ns_per_env_step"] = profiled(r, kw["robots"], stage_steps)
        rows.append({"workload": name, **r})
        if log:
            log(f"{name}: {r['env_steps_per_second']:,.0f} env-steps/s")
    ev = run_eval_bench(trials=eval_trials, groups=eval_groups)
    rows.append({**ev, "workload": f"the Fig. 2a grid, one genotype ({ev['conditions']} conditions x {eval_trials} "
                                   f"trials of {ev['steps']} steps, events recorded)"})
    if log:
        log(f"Fig. 2a grid: {ev['env_steps_per_second']:,.0f} env-steps/s")
    dev = jax.devices()[0]
    lines = [
        "# Performance",
        "",
        f"Measured by `{command}` on {datetime.date.today().isoformat()}: the page is replaced, "
        "not appended, each time it is measured. One env-step is one 0.13 s control step of one whole trial "
        "(all its robots' sensors, controllers and physics substeps); every figure is after compilation. "
        "On a shared (virtual) CPU the same program can time 10-30 % apart from one process to the next, and "
        "a stage timed alone can run slower than in its workload (so the row outside the step can come out "
        "negative): compare figures from one page, or measure a change against its base in one run.",
        "",
        "| | |",
        "|---|---|",
        f"| CPU | {parallel.cpu_model()} |",
        f"| JAX devices | {len(jax.devices())} x {getattr(dev, 'device_kind', str(dev))} ({jax.default_backend()}) |",
        f"| jax / jaxtransport | {jax.__version__} / {__version__} |",
        "",
        "| workload | robots | trials per call | steps per trial | env-steps/s | seconds per call | compile (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        trials = r.get("trials_per_call") or r["conditions"] * r["trials_per_condition"]
        robots = r.get("robots") or "-".join(str(g) for g in (r["groups"][0], r["groups"][-1]))
        secs = r.get("seconds_per_generation", r.get("seconds"))
        lines.append(f"| {r['workload']} | {robots} | {trials:,} | {r['steps']} | {r['env_steps_per_second']:,.0f} | "
                     f"{secs:.2f} | {r['compile_seconds']:.1f} |")
    for r in rows:
        st = r.get("stages_ns_per_env_step")
        if not st:
            continue
        lines += [
            "",
            f"**{r['workload']}**: where the time of one env-step goes, ns per env-step of one device "
            f"({r['n_devices']} device(s), {r['trials_per_device']:,} trials each in {r['chunks']} chunk(s); each "
            f"stage timed alone on {st['stage_trials']:,} trials, one device):",
            "",
            "| stage | ns per env-step |",
            "|---|---|",
            *[f"| {STAGE_NAMES[k]} | {st[k]:,.0f} |" for k in STAGES],
            f"| the bench figure per device (the whole step + outside it) | "
            f"{st['rollout_total'] + st['outside_step']:,.0f} |",
            f"| GA breeding (per genotype and generation) | {st['ga_ns_per_genotype']:,.0f} |",
        ]
    lines += [
        "",
        "The paper's whole experiment is 20 runs x 3000 generations x 100 genotypes x 12 trials x 900 steps "
        f"= 6.5e10 env-steps: {6.48e10 / rows[0]['env_steps_per_second'] / 3600:.1f} hours at the first row's rate.",
        "",
    ]
    return "\n".join(lines), rows
