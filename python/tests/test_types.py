"""The type stubs: the native module has exactly what `_native.pyi` declares, and the package
type-checks against them (mypy)."""

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import stiction
from stiction import _native

PKG = Path(stiction.__file__).parent


def _declared():
    tree = ast.parse((Path(__file__).parents[1] / "stiction" / "_native.pyi").read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names[node.name] = {
                n.name for n in node.body if isinstance(n, ast.FunctionDef)
            }
        elif isinstance(node, ast.FunctionDef):
            names[node.name] = None
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if not node.target.id.startswith("_"):
                names[node.target.id] = None
    return names


def test_the_stubs_declare_the_native_module():
    declared = _declared()
    public = {n for n in dir(_native) if not n.startswith("_")}
    assert public == set(declared)
    for cls, methods in declared.items():
        if methods is None:
            continue
        obj = getattr(_native, cls)
        have = {n for n, _ in inspect.getmembers(obj) if not n.startswith("_")}
        assert methods - {"__init__"} == have, cls


def test_every_public_function_has_a_docstring():
    for name in stiction.__all__:
        obj = getattr(stiction, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__doc__, name


def test_the_package_type_checks():
    pytest.importorskip("mypy")
    root = Path(__file__).parents[1]
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(root / "pyproject.toml"),
         str(root / "stiction")],
        capture_output=True, text=True,
    )
    assert p.returncode == 0, p.stdout + p.stderr
