"""The package ``pipeline.outputs.rerun`` does not shadow the Rerun SDK: each of
its modules imports ``rerun`` absolutely and gets the installed SDK."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pipeline
import pipeline.outputs.rerun as package


def _sdk_imports(path: Path) -> list[tuple[str, str]]:
    """``(alias, dotted name)`` of each ``import rerun...`` in the file; a relative
    import of anything named rerun fails the test (it would be this package)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            # ``import rerun.blueprint`` binds ``rerun``; ``... as rrb`` the sub-module
            found += [(a.asname, a.name) if a.asname else ("rerun", "rerun")
                      for a in node.names if a.name.split(".")[0] == "rerun"]
        elif isinstance(node, ast.ImportFrom) and node.level:
            named = [node.module or ""] + [a.name for a in node.names]
            assert not any(n.split(".")[0] == "rerun" for n in named), (path.name, named)
    return found


def test_every_rerun_import_in_the_package_is_the_sdk():
    pipeline_dir = Path(pipeline.__file__).parent.resolve()
    seen = 0
    for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
        module = importlib.import_module(info.name)
        for alias, name in _sdk_imports(Path(module.__file__)):
            value = getattr(module, alias)  # the modules import the SDK at module level
            assert value.__name__ == name, (info.name, alias, value.__name__)
            assert pipeline_dir not in Path(value.__file__).resolve().parents, (info.name, alias)
            seen += 1
    assert seen >= 7  # every module that logs (all but the byte sink) imports it
