"""Runs every code block of README.md and docs/*.md as a test (Sybil).

- ```python blocks run in one namespace per document, in order;
- ```bash blocks run with ``bash -euo pipefail`` in a fresh temporary directory per
  document, with this venv's ``python`` first on PATH;
- ```yaml blocks must parse;
- ```text blocks are output or diagrams, explicitly not run;
- a block preceded by ``<!-- skip: next "reason" -->`` is skipped, and says why.
tests/test_docs_blocks.py checks that no block has any other language.

The blocks of one document share a namespace, so under pytest-xdist they must run in one
worker: the test command uses ``--dist loadfile``.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml
from sybil import Sybil
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser, SkipParser

ROOT = Path(__file__).resolve().parent


def _run_bash(example) -> None:
    workdir = example.namespace["workdir"]
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["ITDT_REPO"] = str(ROOT)
    env.setdefault("MPLBACKEND", "Agg")
    result = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", example.parsed],
        cwd=workdir,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if result.returncode != 0:
        raise AssertionError(
            f"bash block exited {result.returncode}\n--- stdout\n{result.stdout[-4000:]}"
            f"\n--- stderr\n{result.stderr[-4000:]}"
        )


def _parse_yaml(example) -> None:
    yaml.safe_load(example.parsed)


def _setup(namespace) -> None:
    namespace["workdir"] = tempfile.mkdtemp(prefix="itdt-doc-")
    os.environ.setdefault("MPLBACKEND", "Agg")


def _teardown(namespace) -> None:
    shutil.rmtree(namespace["workdir"], ignore_errors=True)


pytest_collect_file = Sybil(
    parsers=[
        PythonCodeBlockParser(),
        CodeBlockParser(language="bash", evaluator=_run_bash),
        CodeBlockParser(language="yaml", evaluator=_parse_yaml),
        SkipParser(),
    ],
    patterns=["README.md", "docs/*.md"],
    setup=_setup,
    teardown=_teardown,
).pytest()
