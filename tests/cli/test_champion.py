"""cli/champion.py: ``jaxtransport champion`` prints a shipped controller's
card and refuses bad input in one line (exit 2). Selection itself:
tests/io/test_champion.py and tests/cli/test_evaluate.py."""

import pytest

from jaxtransport.cli import main


def test_info_prints_every_shipped_card(capsys):
    assert main(["champion", "--info", "all"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("packaged:paper") and "\n\npackaged:best" in out and "purpose:" in out


@pytest.mark.parametrize("argv, message", [
    (["champion", "nowhere"], "not a directory"),
    (["champion", ".", "--generations", "5-5"], "empty generation range"),
    (["champion"], "name a RUN_DIR"),
    (["champion", ".", "--info", "paper"], "it takes no RUN_DIR"),
    (["champion", "--info", "nope"], "unknown packaged controller 'nope' (packaged: paper, best)"),
    (["champion", ".", "."], "needs --out DIR"),
])
def test_champion_refuses_bad_input(genotype_files, refused, argv, message):
    refused(argv, message)
