"""cli/__init__.py: the ``jaxtransport`` command: help for every command, exit code 2 on bad input,
docs/cli.md names every flag."""

import pytest

from jaxtransport.cli import main

from tests._scripts import ROOT as ROOT_DIR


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

def test_bad_input_exit_code_2(capsys):
    assert main(["bench", "--robots", "0"]) == 2
    assert main(["calibrate", "--groups", "1,3"]) == 2
    assert main(["calibrate", "--groups", "3,65"]) == 2
    assert main(["calibrate", "--world", "mu_contact"]) == 2
    assert main(["calibrate", "--world", "success_distance=3"]) == 2
    err = capsys.readouterr().err
    assert err.count("jaxtransport: error:") == 5 and "\n" == err[-1]
    assert "--groups sizes must be in 2..64, got [65]" in err
    assert "success_distance is set by each check" in err
    with pytest.raises(SystemExit) as e:
        main(["evolve", "--preset", "nope"])
    assert e.value.code == 2

def test_cli_reference_names_every_command_and_flag():
    """docs/cli.md documents every command and every flag the parser has,
    so the reference cannot fall behind the code."""
    import os

    from jaxtransport.cli import build_parser

    root = ROOT_DIR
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
