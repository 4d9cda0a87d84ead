"""One laziness mechanism, which a reader and a type checker can follow.

A package's submodules and names load on first use through
``lazy_loader.attach_stub`` and the ``__init__.pyi`` beside its
``__init__.py``; a module reaches another lazily through its package at the
call site. These tests fail on the other mechanisms (a ``lazy.load`` proxy
of a pipeline module, ``importlib.import_module`` of one by a written name,
a hand-written module ``__getattr__``, ``lazy.attach`` with inline lists),
on a stub missing or out of step with its package, and on a stub name that
does not resolve.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PIPELINE = ROOT / "pipeline"
MODULES = sorted(PIPELINE.rglob("*.py"))
STUBBED = sorted(p for p in PIPELINE.rglob("__init__.py") if "attach_stub" in p.read_text())


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _calls(tree: ast.AST):
    """Every call with its dotted callee name (``lazy.load``, ``import_module``)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = (f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name)
                    else "")
            owner = (f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                     else "")
            yield owner, name, node


def _written_name(node: ast.Call) -> str | None:
    """The module name a call spells out (a string, or an f-string's literal
    start), or None when it is computed."""
    if not node.args:
        return None
    arg = node.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return arg.value
    if isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
        return str(arg.values[0].value)
    return None


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_no_other_laziness_mechanism(path):
    text = path.read_text()
    tree = ast.parse(text, str(path))
    assert 'lazy.load("pipeline.' not in text, "a pipeline module is reached through its package"
    for owner, name, call in _calls(tree):
        written = _written_name(call)
        if name == "load" and owner in ("lazy", "lazy_loader"):
            assert written is not None and not written.startswith(("pipeline", ".")), (
                f"line {call.lineno}: lazy.load of a pipeline module")
        if name in ("import_module", "__import__"):
            # a name computed at run time (the registry's plugin contract) is allowed
            assert written is None or not written.startswith(("pipeline", ".")), (
                f"line {call.lineno}: {name}({written!r}): use the package's attribute")
        if name == "attach" and owner in ("lazy", "lazy_loader"):
            pytest.fail(f"line {call.lineno}: lazy.attach: list the names in __init__.pyi "
                        "and call lazy.attach_stub")
    for node in tree.body:  # PEP 562 at module level
        if isinstance(node, ast.FunctionDef) and node.name in ("__getattr__", "__dir__"):
            pytest.fail(f"line {node.lineno}: a hand-written module {node.name}")


def _stub_imports(stub: Path):
    tree = ast.parse(stub.read_text(), str(stub))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            pytest.fail(f"{_rel(stub)}:{node.lineno}: attach_stub reads only `from . import`")
        if isinstance(node, ast.ImportFrom):
            yield node


@pytest.mark.parametrize("init", STUBBED, ids=_rel)
def test_a_stub_beside_each_attach_stub_lists_the_package(init):
    """The stub exists, holds only what ``attach_stub`` reads the same way a
    type checker does (relative imports, each name exported as itself), and
    lists every submodule of the package (a module that a same-named function
    shadows aside)."""
    stub = init.with_suffix(".pyi")
    assert stub.is_file(), f"{_rel(init)} calls attach_stub without {stub.name}"
    modules, names = set(), set()
    for node in _stub_imports(stub):
        assert node.level == 1, f"{_rel(stub)}:{node.lineno}: only `from .` imports"
        for alias in node.names:
            assert alias.asname in (None, alias.name), (
                f"{_rel(stub)}:{node.lineno}: {alias.name} as {alias.asname}: attach_stub "
                f"would expose it as {alias.name}")
            (names if node.module else modules).add(alias.name)
    pkg = init.parent
    present = {p.stem for p in pkg.glob("*.py") if not p.name.startswith("_")}
    present |= {p.parent.name for p in pkg.glob("*/__init__.py")}
    missing = present - modules - names
    assert not missing, f"{_rel(stub)} does not list {sorted(missing)}"
    assert modules <= present, f"{_rel(stub)} lists no such modules {sorted(modules - present)}"


_RESOLVE = """
import importlib, json, sys
out = {}
for pkg in sys.argv[1:]:
    mod = importlib.import_module(pkg)
    bad = []
    for name in mod.__all__:
        try:
            getattr(mod, name)
        except Exception as err:  # noqa: BLE001 - reported, with its name
            bad.append(f"{name}: {type(err).__name__}: {err}")
    out[pkg] = bad
print(json.dumps(out))
"""


def test_every_name_a_stub_lists_resolves():
    """Each submodule and name of every stub imports (in a fresh interpreter)."""
    packages = [".".join(p.parent.relative_to(ROOT).parts) for p in STUBBED]
    assert "pipeline.model" in packages and "pipeline.outputs.rerun" in packages
    proc = subprocess.run([sys.executable, "-c", _RESOLVE, *packages], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    bad = {k: v for k, v in json.loads(proc.stdout.splitlines()[-1]).items() if v}
    assert not bad, bad


def test_importing_a_package_loads_none_of_its_modules():
    """A stubbed package costs its stub only: ``pipeline.model`` without numpy,
    ``pipeline.outputs`` without pyarrow, matplotlib or rerun."""
    packages = ["pipeline", "pipeline.fit", "pipeline.io", "pipeline.model", "pipeline.outputs"]
    code = (f"import sys, {', '.join(packages)}\n"
            "print(sorted(m for m in sys.modules if m.startswith('pipeline') or m in "
            "('numpy', 'pyarrow', 'matplotlib', 'rerun', 'scipy')))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == repr(packages)
