"""cli/bench.py: ``jaxtransport bench`` prints a JSON line; ``--markdown`` replaces one page."""

import json

import pytest

from jaxtransport import parallel
from jaxtransport.cli import main


@pytest.mark.slow
def test_bench_prints_a_json_line(capsys):
    assert main(["bench", "--runs", "1", "--genotypes", "2", "--trials", "2", "--steps", "3", "--json",
                 "--stage-trials", "8"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    r = json.loads(line)
    assert r["env_steps"] == 12 and r["env_steps_per_second"] > 0 and r["backend"] == "cpu"
    # the accounting of what ran: 1 run x 2 genotypes x 2 trials of 3 steps, 4 robots
    assert r["trials_per_call"] == 4 and r["seconds_per_generation"] > 0 and r["robots"] == 4
    assert r["n_devices"] == parallel.n_devices() and r["trials_per_device"] == parallel.trials_per_device(4)
    assert r["chunks"] >= 1 and r["friction_grid"] == [16, 1]
    for key in ("seconds_per_generation", "compile_seconds", "device", "xla_flops_per_env_step", "peak_host_rss_bytes"):
        assert key in r
    # the CPU model: results differ in their float rounding between CPU models
    assert r["cpu"] == parallel.cpu_model() and r["cpu"]
    st = r["stages_ns_per_env_step"]
    assert st["stage_trials"] == 8
    for key in ("physics", "sensors", "random", "ctrnn", "rollout_total", "ga_ns_per_genotype"):
        assert st[key] > 0
    # the split adds up to the bench figure per device
    per_device = 1e9 * (r["n_devices"] if r["trials_per_device"] < r["trials_per_call"] else 1)
    assert st["rollout_total"] + st["outside_step"] == pytest.approx(per_device / r["env_steps_per_second"], abs=0.2)
    # (no comparison of the stages' times: timings are measured, never asserted;
    # on a loaded machine 8 trials give any order)
    assert main(["bench", "--runs", "1", "--genotypes", "2", "--trials", "2", "--steps", "3", "--json",
                 "--no-stages"]) == 0
    assert "stages_ns_per_env_step" not in json.loads(capsys.readouterr().out.strip().splitlines()[-1])

@pytest.mark.slow
def test_bench_evaluate_workload(capsys):
    assert main(["bench", "--workload", "evaluate", "--groups", "2", "--trials", "2", "--steps", "5", "--json"]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert r["workload"] == "evaluate" and r["conditions"] == 4 and r["env_steps"] == 4 * 2 * 5
    assert r["seconds"] > 0 and r["compile_seconds"] >= 0

@pytest.mark.slow
def test_bench_markdown_writes_one_replaced_page(tmp_path):
    """`bench --markdown`'s page: the header facts, one row per workload and
    the stage split; written again, it is replaced, not appended."""
    from jaxtransport.analysis.bench import performance_markdown

    tiny = (("tiny", dict(runs=1, robots=2, genotypes=2, trials=2, steps=3)),)
    text, rows = performance_markdown(command="cmd", workloads=tiny, eval_trials=1, eval_groups=(3,), stage_steps=2)
    assert text.startswith("# Performance") and "`cmd`" in text and "| jax / jaxtransport |" in text
    assert "| tiny | 2 | 4 | 3 |" in text and len(rows) == 2 and rows[0]["env_steps"] == 12
    assert "| physics (the substeps) |" in text and "hours at the first row's rate" in text
    # the per-stage split of the workload adds up to its bench figure per device
    st = rows[0]["stages_ns_per_env_step"]
    assert "| outside the step (loop, fitness, chunks, devices together) |" in text
    assert f"| the bench figure per device (the whole step + outside it) | {st['rollout_total'] + st['outside_step']:,.0f} |" in text
