"""The scripts of ``scripts/`` as the tests load them: a script's namespace
(its functions and its ``main``), run as a module, not as ``__main__``."""

from __future__ import annotations

import os
import runpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def script(name: str) -> dict:
    """The namespace of ``scripts/NAME.py``."""
    return runpy.run_path(os.path.join(ROOT, "scripts", f"{name}.py"))


def script_main(name: str):
    """The ``main(argv)`` of ``scripts/NAME.py``."""
    return script(name)["main"]
