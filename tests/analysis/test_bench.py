"""analysis/bench.py: the standard workloads of the performance page (the
accounting of a timed workload is asserted in tests/cli/test_bench.py, on
the same call); timings are measured, never asserted."""

from jaxtransport.analysis import bench


def test_the_performance_page_times_the_three_workloads_of_the_issue():
    names = [name for name, _ in bench.PERFORMANCE_WORKLOADS]
    sizes = [(w["runs"], w["robots"]) for _, w in bench.PERFORMANCE_WORKLOADS]
    assert sizes == [(20, 4), (1, 4), (20, 16)] and all(w["genotypes"] == 100 for _, w in bench.PERFORMANCE_WORKLOADS)
    assert len(set(names)) == 3
