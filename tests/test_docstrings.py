"""Every public class and function of the library has a docstring with a ``>>>`` example.

The examples themselves run as doctests (``--doctest-modules`` in pyproject.toml).
A method is covered by its class's example; private names (leading underscore) and
names re-exported from another module are checked where they are defined.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import itdt_rl

# Entry points whose examples are shell commands, documented in their module docstring
# and exercised by tests/ and docs/ through subprocess runs.
CLI_MAINS = {"itdt_rl.train.main", "itdt_rl.evaluate.main", "itdt_rl.plot.main"}


def _public_objects():
    for info in pkgutil.walk_packages(itdt_rl.__path__, prefix="itdt_rl."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj


OBJECTS = sorted(_public_objects(), key=lambda item: item[0])


@pytest.mark.parametrize("qualname,obj", OBJECTS, ids=[q for q, _ in OBJECTS])
def test_public_object_has_an_example(qualname: str, obj) -> None:
    if qualname in CLI_MAINS:
        pytest.skip("a CLI entry point: its examples are shell commands")
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{qualname} has no docstring"
    assert ">>>" in doc, f"{qualname}'s docstring has no >>> example"
