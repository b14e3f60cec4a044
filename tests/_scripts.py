"""The scripts of ``scripts/`` as the tests load them: a script's namespace
(its functions and its ``main``), run as a module, not as ``__main__``."""

from __future__ import annotations

import os
import runpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def script_path(name: str) -> str:
    """``scripts/NAME.py``, else ``scripts/research/NAME.py``."""
    for folder in ("scripts", os.path.join("scripts", "research")):
        path = os.path.join(ROOT, folder, f"{name}.py")
        if os.path.exists(path):
            return path
    raise FileNotFoundError(f"no script {name}.py in scripts/ or scripts/research/")


def script(name: str) -> dict:
    """The namespace of ``scripts/NAME.py`` (or ``scripts/research/NAME.py``)."""
    return runpy.run_path(script_path(name))


def script_main(name: str):
    """The ``main(argv)`` of that script."""
    return script(name)["main"]
