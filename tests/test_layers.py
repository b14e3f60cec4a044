"""The package's layers import only downwards (README, "Layout"):

0. core: the pure model and algorithms (config, world, sensors, ctrnn,
   policies, scenarios, env, rollout, fitness, evolution engine, GA, ES);
1. analysis over the core (``analysis/``) and the brax adapter (``envs``);
2. output: files, the ``io/`` package (run directories, the evolution
   driver, genotype sources, shipped controllers, champion and evaluation
   files, summaries), figures (``viz/``);
3. the command line (``cli``: one module per command).

The tests mirror the package: every module with code has its own test file
(:func:`file_of`).

Read from the source (every ``import`` statement, including those inside
functions), so nothing is imported to check it.
"""

from __future__ import annotations

import ast
import os

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "jaxtransport")

CORE, ANALYSIS, OUTPUT, CLI = 0, 1, 2, 3
LAYERS = {
    "jaxtransport": CORE,
    "jaxtransport.struct": CORE,
    "jaxtransport.config": CORE,
    "jaxtransport.noise": CORE,
    "jaxtransport.parallel": CORE,
    "jaxtransport.world": CORE,
    "jaxtransport.sensors": CORE,
    "jaxtransport.ctrnn": CORE,
    "jaxtransport.policies": CORE,
    "jaxtransport.scenarios": CORE,
    "jaxtransport.env": CORE,
    "jaxtransport.rollout": CORE,
    "jaxtransport.fitness": CORE,
    "jaxtransport.evolution": CORE,
    "jaxtransport.evolution.ga": CORE,
    "jaxtransport.evolution.es": CORE,
    "jaxtransport.evolution.engine": CORE,
    "jaxtransport.evolution.strategy": CORE,
    "jaxtransport.evolution.objectives": CORE,
    "jaxtransport.evolution.hooks": CORE,
    "jaxtransport.evolution.contrast": CORE,
    "jaxtransport.analysis": ANALYSIS,
    "jaxtransport.envs": ANALYSIS,
    "jaxtransport.task": ANALYSIS,
    "jaxtransport.vector_env": ANALYSIS,
    "jaxtransport.files": OUTPUT,
    "jaxtransport.io": OUTPUT,
    "jaxtransport.viz": OUTPUT,
    "jaxtransport.cli": CLI,
    "jaxtransport.__main__": CLI,
}
NAMES = {CORE: "core", ANALYSIS: "analysis", OUTPUT: "output", CLI: "cli"}


def modules() -> dict[str, str]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    base = os.path.dirname(ROOT)
    for d, _, files in os.walk(ROOT):
        for f in files:
            if f.endswith(".py"):
                rel = os.path.relpath(os.path.join(d, f), base)[:-3].replace(os.sep, ".")
                out[rel.removesuffix(".__init__")] = os.path.join(d, f)
    return out


def layer(module: str) -> int:
    """The layer of ``module``: its own entry, else its package's (world.step -> world)."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in LAYERS:
            return LAYERS[name]
    raise KeyError(module)


def _targets(nodes, known: dict) -> set[str]:
    """The jaxtransport modules the import statements among ``nodes`` name
    (``from pkg import mod`` resolved to the module)."""
    out = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "jaxtransport"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "jaxtransport":
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if sub in known else node.module)
    return out


def imports(path: str, known: dict) -> set[str]:
    """The jaxtransport modules ``path`` imports anywhere (inside functions too)."""
    return _targets(ast.walk(ast.parse(open(path).read())), known)


def third_party(path: str) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module.split(".")[0])
    return out


def test_every_module_has_a_layer():
    missing = []
    for m in modules():
        try:
            layer(m)
        except KeyError:
            missing.append(m)
    assert not missing, f"modules without a layer (add them to LAYERS and the README): {missing}"


def test_layers_import_only_downwards():
    known = modules()
    upward = []
    for m, path in known.items():
        for target in imports(path, known):
            if layer(target) > layer(m):
                upward.append(f"{m} ({NAMES[layer(m)]}) imports {target} ({NAMES[layer(target)]})")
    assert not upward, "\n".join(upward)


def test_only_viz_draws_and_only_envs_imports_brax():
    known = modules()
    for m, path in known.items():
        used = third_party(path)
        if not m.startswith("jaxtransport.viz"):
            assert "matplotlib" not in used, f"{m} imports matplotlib (drawing belongs in jaxtransport.viz)"
        if m != "jaxtransport.envs":
            assert not used & {"brax", "flax"}, f"{m} imports brax (only jaxtransport.envs may)"
        if m != "jaxtransport.vector_env":
            assert "gymnasium" not in used, f"{m} imports gymnasium (only jaxtransport.vector_env may)"


def test_the_check_sees_an_upward_import(tmp_path):
    """The checker itself: a core module importing the CLI is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from jaxtransport import cli\n    from jaxtransport.analysis.grid import evaluate_grid\n")
    got = imports(str(bad), modules())
    assert got == {"jaxtransport.cli", "jaxtransport.analysis.grid"}
    assert max(layer(t) for t in got) > layer("jaxtransport.rollout")


def file_of(module: str, path: str) -> str | None:
    """The test file of a module: ``jaxtransport/a/b.py`` -> ``tests/a/test_b.py``;
    a package's ``__init__`` -> ``tests/a/test_a.py`` (the top package's
    ``tests/test_jaxtransport.py``, as is ``__main__``'s); None for a module
    with no code (a docstring, imports)."""
    tree = ast.parse(open(path).read())
    if not [n for n in tree.body if not isinstance(n, (ast.Expr, ast.Import, ast.ImportFrom))]:
        return None
    parts = module.split(".")[1:]
    if path.endswith("__init__.py"):
        return os.path.join("tests", *parts, f"test_{parts[-1] if parts else 'jaxtransport'}.py")
    if parts == ["__main__"]:
        return os.path.join("tests", "test_jaxtransport.py")
    return os.path.join("tests", *parts[:-1], f"test_{parts[-1]}.py")


def test_every_module_has_its_own_test_file():
    root = os.path.dirname(ROOT)
    missing = sorted(f"{m} -> {t}" for m, path in modules().items()
                     if (t := file_of(m, path)) and not os.path.exists(os.path.join(root, t)))
    assert not missing, "modules without a test file:\n" + "\n".join(missing)
    # and every test folder is a package (pytest imports tests/a/test_b.py as tests.a.test_b)
    for d, _, files in os.walk(os.path.join(root, "tests")):
        if any(f.startswith("test_") for f in files):
            assert os.path.exists(os.path.join(d, "__init__.py")), d


def top_level_imports(path: str, known: dict) -> set[str]:
    """The jaxtransport modules ``path`` imports at module level (and under a
    module-level with / if / try, which run at import too), not inside functions."""
    nodes = []
    for node in ast.parse(open(path).read()).body:
        nodes += list(ast.walk(node)) if isinstance(node, (ast.With, ast.If, ast.Try)) else [node]
    return _targets(nodes, known)


def test_no_import_cycle_at_module_level():
    """Importing any module never needs a module that (transitively) needs it
    (imports inside functions run later and may point anywhere downwards)."""
    known = modules()
    graph = {m: {t for t in top_level_imports(p, known) if t in known and t != m} for m, p in known.items()}
    state: dict = {}

    def visit(m, path):
        if state.get(m) == "done":
            return
        assert state.get(m) != "open", "import cycle: " + " -> ".join(path + [m])
        state[m] = "open"
        for t in sorted(graph[m]):
            visit(t, path + [m])
        state[m] = "done"

    for m in sorted(graph):
        visit(m, [])
