"""analysis/bench.py: the standard workloads of the performance page (the
accounting of a timed workload is asserted in tests/cli/test_bench.py, on
the same call); timings are measured, never asserted."""

from jaxtransport.analysis import bench


def test_the_performance_page_times_the_workloads_of_the_issues():
    names = [name for name, _ in bench.PERFORMANCE_WORKLOADS]
    sizes = [(w["runs"], w["robots"]) for _, w in bench.PERFORMANCE_WORKLOADS]
    assert sizes == [(20, 4), (1, 4), (20, 16), (1, 64)]
    assert all(w["genotypes"] == 100 for _, w in bench.PERFORMANCE_WORKLOADS) and len(set(names)) == 4
    assert set(bench.STAGES) <= set(bench.STAGE_NAMES)


def test_outside_the_step_is_the_bench_figure_per_device_minus_the_step():
    """2 devices each run half of 24,000 trials at 500,000 env-steps/s in
    all: 4,000 ns per env-step per device, 2,500 of them in the step."""
    r = dict(n_devices=2, trials_per_device=12000, trials_per_call=24000, env_steps_per_second=500000.0, chunks=8)
    assert bench.outside_step(r, {"rollout_total": 2500.0}) == 1500.0
    assert bench.chunk_trials(r) == 1500
    one = dict(r, trials_per_device=24000)  # a batch that does not split runs on one device
    assert bench.outside_step(one, {"rollout_total": 1500.0}) == 500.0
