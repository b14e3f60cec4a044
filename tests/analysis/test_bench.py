"""analysis/bench.py: the benchmark's accounting (trials, env-steps, chunks)
on a tiny workload; timings are measured, never asserted."""

import pytest

from jaxtransport import parallel
from jaxtransport.analysis import bench


@pytest.mark.slow
def test_run_bench_counts_what_it_ran():
    r = bench.run_bench(runs=1, robots=2, genotypes=2, trials=2, steps=2)
    assert r["trials_per_call"] == 4 and r["env_steps"] == 8
    assert r["env_steps_per_second"] > 0 and r["seconds_per_generation"] > 0
    assert r["n_devices"] == parallel.n_devices() and r["trials_per_device"] == parallel.trials_per_device(4)
    assert r["chunks"] >= 1 and r["robots"] == 2 and r["friction_grid"] == [16, 1]


def test_the_performance_page_times_the_three_workloads_of_the_issue():
    names = [name for name, _ in bench.PERFORMANCE_WORKLOADS]
    sizes = [(w["runs"], w["robots"]) for _, w in bench.PERFORMANCE_WORKLOADS]
    assert sizes == [(20, 4), (1, 4), (20, 16)] and all(w["genotypes"] == 100 for _, w in bench.PERFORMANCE_WORKLOADS)
    assert len(set(names)) == 3
