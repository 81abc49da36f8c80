"""The public API of autorot.ft is pinned (design.md rule 1)."""

import ast
import sys
from pathlib import Path

import autorot.ft as ft


def test_public_names():
    assert sorted(ft.__all__) == [
        "CrossPivots",
        "CrossResult",
        "CrossStatus",
        "FTFileError",
        "FunctionTrain",
        "Grid",
        "Stencil",
        "cross",
    ]
    for name in ft.__all__:
        assert getattr(ft, name).__module__.startswith("autorot.ft._")


def test_ft_file_error_is_a_value_error():
    assert issubclass(ft.FTFileError, ValueError)


def test_ft_imports_nothing_of_the_project():
    # ft is a leaf layer (design.md "Layers"): only the standard library, numpy, scipy and teneva
    allowed = {"numpy", "scipy", "teneva", "__future__"} | set(sys.stdlib_module_names)
    for path in Path(ft.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert node.level <= 1, f"{path.name} imports from outside autorot.ft"
                names = [node.module] if node.level == 0 and node.module else []
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                assert name.split(".")[0] in allowed, f"{path.name} imports {name}"
