"""The layering rule: controller/ never imports gymnasium, mujoco, torch or stable_baselines3 (it can drive a real
robot), vkc_gym/ never imports torch, SB3 or Ray, evaluation/ never imports torch/SB3 except through training and
never Ray (it reads the search's files)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FORBIDDEN = {
    "controller": {
        "gymnasium",
        "gym",
        "mujoco",
        "torch",
        "stable_baselines3",
        "ray",
        "vkc_gym",
        "training",
        "evaluation",
    },
    "vkc_gym": {"torch", "stable_baselines3", "ray", "training", "evaluation"},
    "evaluation": {"stable_baselines3", "torch", "ray"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_forbidden_imports_in_source(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"{package}/ has no Python files"
    for f in files:
        bad = _imports(f) & FORBIDDEN[package]
        assert not bad, f"{f.relative_to(ROOT)} imports {sorted(bad)}"


def test_importing_controller_loads_none_of_them():
    code = (
        "import sys, controller, controller.kinematics\n"
        "import pkgutil, importlib\n"
        "for m in pkgutil.walk_packages(controller.__path__, 'controller.'):\n"
        "    if not m.name.endswith('.bench'): importlib.import_module(m.name)\n"
        "bad = [m for m in ('gymnasium', 'mujoco', 'torch', 'stable_baselines3') if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "", f"importing controller pulled in {out.stdout.strip()}"
