"""The command line: help, JSON output, bad input."""

import json

import pytest

from jaxtransport.cli import int_list, main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("evolve", "champion", "evaluate", "behaviour", "render", "calibrate", "bench"):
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


def test_bench_prints_a_json_line(capsys):
    assert main(["bench", "--runs", "1", "--genotypes", "2", "--trials", "2", "--steps", "3", "--json",
                 "--stage-trials", "8"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    r = json.loads(line)
    assert r["env_steps"] == 12 and r["env_steps_per_second"] > 0 and r["backend"] == "cpu"
    for key in ("seconds_per_generation", "compile_seconds", "device", "xla_flops_per_env_step", "peak_host_rss_bytes"):
        assert key in r
    st = r["stages_ns_per_env_step"]
    assert st["stage_trials"] == 8
    for key in ("physics", "sensors", "random", "ctrnn", "rollout_total", "ga_ns_per_genotype"):
        assert st[key] > 0
    # (no comparison of the stages' times: timings are measured, never asserted;
    # on a loaded machine 8 trials give any order)
    assert main(["bench", "--runs", "1", "--genotypes", "2", "--trials", "2", "--steps", "3", "--json",
                 "--no-stages"]) == 0
    assert "stages_ns_per_env_step" not in json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_bench_evaluate_workload(capsys):
    assert main(["bench", "--workload", "evaluate", "--groups", "2", "--trials", "2", "--steps", "5", "--json"]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert r["workload"] == "evaluate" and r["conditions"] == 4 and r["env_steps"] == 4 * 2 * 5
    assert r["seconds"] > 0 and r["compile_seconds"] >= 0


def test_bad_input_exit_code_2(capsys):
    assert main(["bench", "--robots", "0"]) == 2
    assert main(["calibrate", "--groups", "1,3"]) == 2
    err = capsys.readouterr().err
    assert err.count("jaxtransport: error:") == 2 and "\n" == err[-1]
    with pytest.raises(SystemExit) as e:
        main(["evolve", "--preset", "nope"])
    assert e.value.code == 2
