"""The README's library snippets run as written (the newcomer's first code)."""

from __future__ import annotations

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def snippets() -> list[str]:
    text = open(os.path.join(ROOT, "README.md")).read()
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_readme_is_a_short_map():
    """At most ~300 lines, the Fig. 2a command on a shipped controller in
    the first 120, no timing logs or commit hashes."""
    lines = open(os.path.join(ROOT, "README.md")).read().splitlines()
    assert len(lines) <= 300
    first = "\n".join(lines[:120])
    assert "jaxtransport evaluate packaged:paper --trials 100" in first
    assert not re.search(r"\b[0-9a-f]{7,40}\b", "\n".join(lines).replace("0x", "")), "a commit hash in the README"
    assert "TODO" not in "\n".join(lines)


def test_results_readme_names_every_run_directory():
    """results/README.md is the index of results/: every directory there is
    in its table, and every directory the table names exists."""
    text = open(os.path.join(ROOT, "results", "README.md")).read()
    named = set(re.findall(r"^\| (`[^|]+`) \|", text, re.M))
    named = {n.strip("`") for cell in named for n in re.findall(r"`([^`]+)`", cell)}
    present = {d for d in os.listdir(os.path.join(ROOT, "results")) if os.path.isdir(os.path.join(ROOT, "results", d))}
    assert present - named == set(), "results/ directories not in results/README.md"
    assert named - present == set(), "results/README.md names directories that are not there"


def test_readme_snippets_run(tmp_path, monkeypatch, capsys):
    """The batch, the custom grid and the world snippets, in one namespace;
    the brax one needs the extra; the evolution one is the slow test below."""
    monkeypatch.chdir(tmp_path)
    blocks = snippets()
    assert len(blocks) >= 5
    ns: dict = {}
    for code in blocks:
        if "brax" in code or "evolve(" in code or "vector_env" in code:  # extras / slow: their own tests
            continue
        code = code.replace("256)", "8)").replace("steps=900", "steps=20").replace("trials=10", "trials=1")
        code = code.replace("groups=(3, 4)", "groups=(3,)")
        exec(compile(code, "README.md", "exec"), ns)
    out = capsys.readouterr().out.split("\n")
    assert float(out[0]) >= 0.0 and "3 robots / 30 cm / 450 g" in out[1]


@pytest.mark.slow
def test_readme_evolution_snippet_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (code,) = [b for b in snippets() if "evolve(" in b]
    code = code.replace("generations=5", "generations=1, trials=2, steps=20, population=10, n_elite=1, n_parents=6")
    exec(compile(code, "README.md", "exec"), {})
    assert os.path.exists(os.path.join("runs", "es", "stats.csv"))
