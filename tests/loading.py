"""The repository's scripts and benchmarks (which are not a package) as modules, for the
tests of their parts."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: Path, *siblings: str):
    """The script at ``path`` as a module named by its stem, registered in ``sys.modules``.
    ``siblings``: the modules of its folder that it imports by their bare names (as a
    script run from its folder finds them), loaded first under those names."""
    for name in (*siblings, path.stem):
        spec = importlib.util.spec_from_file_location(name, path.parent / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return module
