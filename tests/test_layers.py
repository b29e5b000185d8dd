"""Code health: ruff is clean and data flows one way (a lower layer never imports a higher one)."""

import ast
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# module prefix -> prefixes it must never import
FORBIDDEN = {
    "learning": ("biped", "reference"),
    "reference": ("biped.task", "biped.sim", "biped.env", "biped.analysis", "biped.cli", "biped.training",
                  "biped.play", "learning"),
    "biped.robot": ("reference", "learning", "biped.task", "biped.sim"),
    "biped.kinematics": ("reference", "learning", "biped.task", "biped.sim"),
    "biped.gait": ("reference", "learning", "biped.task", "biped.sim"),
    "biped.modelgen": ("reference", "learning", "biped.task", "biped.sim"),
    "biped.constants": ("reference", "learning", "biped.task", "biped.sim"),
    "biped.sim": ("learning", "biped.analysis", "biped.cli"),
    "biped.task": ("learning", "biped.analysis", "biped.cli", "biped.training"),
    "biped.analysis": ("learning", "biped.cli", "biped.training"),
    "biped.env": ("learning", "biped.cli", "biped.training"),
}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_layering():
    violations = []
    for package in ("biped", "reference", "learning"):
        for path in (ROOT / package).rglob("*.py"):
            module = _module_name(path)
            for prefix, forbidden in FORBIDDEN.items():
                if module == prefix or module.startswith(prefix + "."):
                    for imported in _imports(path):
                        if any(imported == f or imported.startswith(f + ".") for f in forbidden):
                            violations.append(f"{module} imports {imported}")
    assert not violations, violations


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is in the dev extra")
def test_ruff_clean():
    result = subprocess.run(["ruff", "check", "--output-format", "concise", str(ROOT)],
                            capture_output=True, text=True, check=False, cwd=ROOT)
    assert result.returncode == 0, result.stdout[-3000:]
