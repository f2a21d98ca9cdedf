"""The packages' import graph, every import counted (inside functions too): runtime packages (what a node runs) never
import the offline layer under tools/ (generator, bag conversion, training, graph launcher, evaluation, command line),
gpr_saliency and gpr_odom never import each other, gpr_common imports no other package of the project, and no two
packages import each other. Every runtime package's package.xml declares what its modules import (ROS declares a
Python package's dependencies there; its setup.py only needs setuptools)."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ("gpr_common", "gpr_preproc", "gpr_saliency", "gpr_odom", "gpr_fusion")
TOOLS = ("bag_convert", "gpr_sim", "gpr_training", "gpr_graph", "gpr_eval", "gpr_loc")
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "torch": "python3-torch", "yaml": "python3-yaml",
               "pywt": "python3-pywt", "gtsam": "python3-gtsam"}
"""The rosdep key of each third-party Python package a runtime package may import."""


def package_of(path: Path, root: Path) -> str | None:
    """The project package a source file belongs to (src/<pkg>/<pkg>/... or tools/<pkg>/...), or None."""
    rel = path.relative_to(root).parts
    if rel[0] == "src" and len(rel) >= 4 and rel[1] != "vendor":
        return rel[2]
    if rel[0] == "tools" and len(rel) >= 3:
        return rel[1]
    return None


def imported_names(path: Path) -> set[str]:
    """The top-level names of every absolute import in a source file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def import_edges(root: Path) -> set[tuple[str, str, str]]:
    """Every (file relative to root, its package, imported project package) of the tree's source files."""
    files = [p for base in ("src", "tools") for p in sorted((root / base).rglob("*.py"))]
    packages = {package_of(p, root) for p in files} - {None}
    out = set()
    for path in files:
        own = package_of(path, root)
        if own is None:
            continue
        for top in imported_names(path) & packages - {own}:
            out.add((path.relative_to(root).as_posix(), own, top))
    return out


def broken_rules(edges: set[tuple[str, str, str]]) -> dict[tuple[str, str], str]:
    """(file, imported package) -> the rule it breaks."""
    pairs = {(a, b) for _, a, b in edges}
    out = {}
    for file, a, b in edges:
        if a in RUNTIME and b in TOOLS:
            out[(file, b)] = f"runtime package {a} imports the tool {b}"
        elif {a, b} == {"gpr_saliency", "gpr_odom"}:
            out[(file, b)] = f"{a} imports {b}: the two networks' packages stay apart"
        elif a == "gpr_common":
            out[(file, b)] = f"gpr_common imports {b}"
        elif (b, a) in pairs:
            out[(file, b)] = f"{a} and {b} import each other"
    return out


def test_no_import_edge_breaks_a_rule():
    broken = broken_rules(import_edges(ROOT))
    assert not broken, "\n".join(f"{file} -> {pkg}: {why}" for (file, pkg), why in sorted(broken.items()))


@pytest.mark.parametrize("package", RUNTIME)
def test_a_runtime_package_xml_declares_every_package_its_modules_import(package):
    xml = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    declared = {e.text for tag in ("depend", "exec_depend") for e in xml.iter(tag)}
    imported = set().union(*map(imported_names, (ROOT / "src" / package / package).rglob("*.py")))
    needed = {ROSDEP_KEYS.get(name, name) for name in imported - set(sys.stdlib_module_names) - {package}}
    assert needed <= declared, f"src/{package}/package.xml does not declare {sorted(needed - declared)}"


@pytest.mark.parametrize(("file", "text", "why"), [
    ("src/gpr_fusion/gpr_fusion/extra.py", "def f():\n    from gpr_sim import simulate\n", "imports the tool"),
    ("src/gpr_odom/gpr_odom/extra.py", "import gpr_saliency.model\n", "stay apart"),
    ("src/gpr_common/gpr_common/extra.py", "from gpr_fusion import FusionConfig\n", "gpr_common imports"),
    ("tools/gpr_sim/extra.py", "from gpr_eval import report\n", "import each other"),
])
def test_a_planted_bad_import_is_found(tmp_path, file, text, why):
    for name in ("gpr_common", "gpr_fusion", "gpr_odom", "gpr_saliency"):
        (tmp_path / "src" / name / name).mkdir(parents=True)
        (tmp_path / "src" / name / name / "__init__.py").write_text("")
    for name in ("gpr_sim", "gpr_eval"):
        (tmp_path / "tools" / name).mkdir(parents=True)
        (tmp_path / "tools" / name / "__init__.py").write_text("")
    (tmp_path / "tools" / "gpr_eval" / "uses_sim.py").write_text("from gpr_sim import x\n")
    (tmp_path / file).write_text(text)
    broken = broken_rules(import_edges(tmp_path))
    assert any(f == file and why in reason for (f, _), reason in broken.items()), broken
