"""The analyses under analyses/ are scripts, not packages: `load_analysis(NAME)` imports analyses/NAME.py, and
`run_analysis(NAME, *args)` runs it as ``python analyses/NAME.py ARGS`` from the repository root."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def load_analysis():
    cache: dict[str, ModuleType] = {}

    def load(name: str) -> ModuleType:
        if name not in cache:
            spec = importlib.util.spec_from_file_location(f"analyses_{name}", REPO / "analyses" / f"{name}.py")
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module  # dataclasses look their module up there
            spec.loader.exec_module(module)
            cache[name] = module
        return cache[name]

    return load


@pytest.fixture(scope="session")
def run_analysis():
    def run(name: str, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, f"analyses/{name}.py", *args], cwd=REPO, capture_output=True,
                              text=True, timeout=120)

    return run
