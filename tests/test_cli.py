"""The command line: help, JSON output, bad input."""

import json

import pytest

from jaxtransport import parallel
from jaxtransport.cli import main
from jaxtransport.cli.args import int_list


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("evolve", "champion", "evaluate", "behaviour", "render", "summary", "calibrate", "bench"):
        assert cmd in out


def test_every_command_has_help(capsys):
    """argparse formats help lazily: a stray '%' in one option's help only fails when --help is asked for."""
    import argparse

    from jaxtransport.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 7
    for name in sub.choices:
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0, name
        assert "usage:" in capsys.readouterr().out, name


def test_group_lists():
    assert int_list("3,4,5,6") == (3, 4, 5, 6)
    assert int_list("3-6,8") == (3, 4, 5, 6, 8)


@pytest.mark.slow
def test_bench_prints_a_json_line(capsys):
    assert main(["bench", "--runs", "1", "--genotypes", "2", "--trials", "2", "--steps", "3", "--json",
                 "--stage-trials", "8"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    r = json.loads(line)
    assert r["env_steps"] == 12 and r["env_steps_per_second"] > 0 and r["backend"] == "cpu"
    for key in ("seconds_per_generation", "compile_seconds", "device", "xla_flops_per_env_step", "peak_host_rss_bytes"):
        assert key in r
    # the CPU model: results differ in their float rounding between CPU models
    assert r["cpu"] == parallel.cpu_model() and r["cpu"]
    st = r["stages_ns_per_env_step"]
    assert st["stage_trials"] == 8
    for key in ("physics", "sensors", "random", "ctrnn", "rollout_total", "ga_ns_per_genotype"):
        assert st[key] > 0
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


def test_bad_input_exit_code_2(capsys):
    assert main(["bench", "--robots", "0"]) == 2
    assert main(["calibrate", "--groups", "1,3"]) == 2
    assert main(["calibrate", "--world", "mu_contact"]) == 2
    assert main(["calibrate", "--world", "success_distance=3"]) == 2
    err = capsys.readouterr().err
    assert err.count("jaxtransport: error:") == 4 and "\n" == err[-1]
    assert "success_distance is set by each check" in err
    with pytest.raises(SystemExit) as e:
        main(["evolve", "--preset", "nope"])
    assert e.value.code == 2


def _stats_run(path, columns=9):
    """A run directory with hand-made stats: run 0's best genotype first moves
    the object 1 m in generation 2 and is fittest in generation 3, its
    largest f2 is in generation 4; run 1 never moves it."""
    import numpy as np

    from jaxtransport.evolution.engine import EvoConfig
    from jaxtransport.io.rundir import RunState, prepare_run_dir, write_outputs

    cfg = EvoConfig(runs=2, generations=8, population=4, trials=2, steps=10)
    prepare_run_dir(path, cfg)
    stats = np.zeros((2, 5, 9), np.float32)
    stats[0, :, 0] = [3.0, 3.5, 4.9, 5.4, 5.1]  # best fitness
    stats[0, :, 3:6] = [[4, 0.1, 1], [4, 0.4, 1], [4, 1.2, 0.3], [4, 1.8, 0.4], [4, 1.9, 0.8]]
    stats[0, :, 7] = [0, 0.1, 0.2, 0.3, 0.25]  # population mean f2
    stats[1, :, 0] = [3.0, 3.2, 3.1, 3.2, 3.3]
    stats[1, :, 3:6] = [4, 0.3, 1]
    best = np.zeros((2, 5, 165), np.float32)
    write_outputs(path, cfg, RunState(np.zeros((2, 4, 165), np.float32), 5, stats[:, :, :columns], best), plot=False)


def test_summary_reads_what_results_quote(tmp_path, capsys):
    from jaxtransport.io.summaries import run_summary

    run = str(tmp_path / "run")
    _stats_run(run)
    sm = run_summary(run)
    assert (sm["generations"], sm["generations_run"], sm["generations_planned"]) == (5, 5, 8)
    r0, r1 = sm["runs"]
    assert (r0["best_generation"], r0["first_moved"], r0["max_f2_generation"]) == (3, 2, 4)
    assert r0["best"] == pytest.approx(5.4) and r0["best_f2"] == pytest.approx(1.8)
    assert r0["last_mean_f2"] == pytest.approx(0.25) and r1["first_moved"] is None
    # the first 2 generations only: no transport yet; --moved moves the bar
    assert run_summary(run, 2)["runs"][0]["first_moved"] is None
    assert run_summary(run, moved=1.85)["runs"][0]["first_moved"] == 4
    # --sustain W: the first of W consecutive generations at the bar (f2 1.2, 1.8, 1.9 from generation 2)
    assert [run_summary(run, sustain=w)["runs"][0]["first_moved"] for w in (2, 3, 4)] == [2, 2, None]
    assert run_summary(run, moved=1.5, sustain=2)["runs"][0]["first_moved"] == 3
    assert main(["summary", run]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith(f"| {run} ")]
    assert len(rows) == 2
    assert "| 0 | 5 of 8 | 5.400 (3: 4.00, 1.800 m, 0.400) | 1.900 m (4) | 2 | 0.250 m |" in rows[0]
    assert "| never |" in rows[1]
    assert main(["summary", run, "--at", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["best_generation"] == 2
    assert main(["summary", run, "--sustain", "4"]) == 0
    out = capsys.readouterr().out
    assert "first generation with best f2 >= 1 m for 4 generations |" in out
    assert "| 1.900 m (4) | never | 0.250 m |" in out
    for args, message in ((["--at", "6"], "has 5 generations"), (["--at", "0"], "--at must be >= 1"),
                          (["--sustain", "0"], "--sustain must be >= 1")):
        assert main(["summary", run] + args) == 2
        assert message in capsys.readouterr().err
    assert main(["summary", str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_summary_blocks(tmp_path, capsys):
    """--blocks B --from G: per run the means over each B generations from G
    (the last block may be shorter); --from alone, B < 1, G outside: exit 2."""
    from jaxtransport.io.summaries import run_blocks

    run = str(tmp_path / "run")
    _stats_run(run)
    t = run_blocks(run, 2, start=1)
    b0 = t["runs"][0]["blocks"]
    assert [(b["first"], b["last"]) for b in b0] == [(1, 2), (3, 4)]
    assert [b["best"] for b in b0] == pytest.approx([4.2, 5.25])
    assert [b["best_f2"] for b in b0] == pytest.approx([0.8, 1.85])
    assert [b["mean_f2"] for b in b0] == pytest.approx([0.15, 0.275])
    assert "best_contrast" not in b0[0]  # evolved without --table1-trials
    assert [(b["first"], b["last"]) for b in run_blocks(run, 2, generations=3)["runs"][1]["blocks"]] == [(0, 1), (2, 2)]
    assert main(["summary", run, "--blocks", "2", "--from", "1"]) == 0
    out = capsys.readouterr().out
    assert f"{run}: means per 2 generations" in out
    assert "| 0 | 3-4 | 5.25 | 0.00 | 1.85 m | 0.28 m |" in out and "| 1 | 1-2 | 3.15 |" in out
    assert main(["summary", run, "--blocks", "5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["blocks"][0]["best"] == pytest.approx(4.38)
    for args, message in ((["--from", "1"], "--from needs --blocks"), (["--blocks", "0"], "--blocks must be >= 1"),
                          (["--blocks", "2", "--from", "5"], "outside its first 5 generations"),
                          (["--blocks", "2", "--from", "-1"], "--from must be >= 0")):
        assert main(["summary", run] + args) == 2
        assert message in capsys.readouterr().err


def test_summary_of_a_run_without_fitness_components(tmp_path, capsys):
    """stats.csv written before the components existed: best fitness only."""
    run = str(tmp_path / "old")
    _stats_run(run, columns=3)
    assert main(["summary", run]) == 0
    row = next(r for r in capsys.readouterr().out.splitlines() if r.startswith(f"| {run} "))
    assert "5.400 (3: n/a, n/a m, n/a) | n/a m (n/a) | never |" in row
    # --blocks on it: fitness means, the missing f2 columns n/a (None in JSON), not 0 or NaN
    assert main(["summary", run, "--blocks", "5"]) == 0
    out = capsys.readouterr().out
    assert "| 0 | 0-4 | 4.38 |" in out and "| n/a m | n/a m |" in out and "nan" not in out
    assert main(["summary", run, "--blocks", "5", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)["runs"][0]["blocks"][0]
    assert b["best"] == pytest.approx(4.38) and b["best_f2"] is None and b["mean_f2"] is None


@pytest.mark.slow
def test_bench_markdown_writes_one_replaced_page(tmp_path):
    """`bench --markdown`'s page: the header facts, one row per workload and
    the stage split; written again, it is replaced, not appended."""
    from jaxtransport.analysis.bench import performance_markdown

    tiny = (("tiny", dict(runs=1, robots=2, genotypes=2, trials=2, steps=3)),)
    text, rows = performance_markdown(command="cmd", workloads=tiny, eval_trials=1, eval_groups=(3,), stage_trials=2)
    assert text.startswith("# Performance") and "`cmd`" in text and "| jax / jaxtransport |" in text
    assert "| tiny | 2 | 4 | 3 |" in text and len(rows) == 2 and rows[0]["env_steps"] == 12
    assert "| physics |" in text and "hours at the first row's rate" in text


def test_cli_reference_names_every_command_and_flag():
    """docs/cli.md documents every command and every flag the parser has,
    so the reference cannot fall behind the code."""
    import os

    from jaxtransport.cli import build_parser

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    doc = open(os.path.join(root, "docs", "cli.md")).read()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert len(sub.choices) >= 10
    missing = []
    for name, p in sub.choices.items():
        if f"## `jaxtransport {name}`" not in doc:
            missing.append(name)
        for action in p._actions:
            missing += [f"{name} {o}" for o in action.option_strings if o.startswith("--") and o not in doc]
    assert not missing, f"not in docs/cli.md: {missing}"
