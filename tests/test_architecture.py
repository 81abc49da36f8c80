"""Layering of design.md (imports only point down) and the curated public API."""

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import autorot

SRC = Path(autorot.__file__).parent
# layer -> the autorot layers it may import (design.md "Layers")
ALLOWED = {
    "vehicle": set(),
    "model": {"vehicle"},
    "sim6dof": {"vehicle"},
    "ft": set(),
    "dp": {"ft", "model", "vehicle"},
    "baselines": {"model", "vehicle", "planning", "dp"},  # dp: the problem's cost, one definition
    "planning": {"dp", "model", "ft", "vehicle"},
    "tracking": {"sim6dof", "planning", "vehicle", "model"},
    "analysis": {"planning", "tracking", "sim6dof", "dp", "model", "ft", "vehicle", "baselines"},
    "io": {"dp", "ft", "model", "planning", "vehicle", "analysis"},
    "plotting": {"planning", "dp", "model", "sim6dof", "tracking", "analysis", "vehicle", "io"},
    "cli": None,  # the top: may import anything
    "_api": None,  # the top-level API's wrappers, beside the CLI
}
THIRD_PARTY_HOME = {
    "casadi": {"baselines"},
    "matplotlib": {"plotting"},
    "dask": {"analysis"},
    "distributed": {"analysis"},
    "xarray": {"analysis"},  # sweep results (the [dist] extra), imported lazily
}


def _layer(path: Path) -> str:
    rel = path.relative_to(SRC).parts
    return rel[0].removesuffix(".py")


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module:
                yield node.module.split(".")
            elif node.level > 0:
                base = list(path.relative_to(SRC).parts[:-1])
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                mod = (node.module or "").split(".") if node.module else []
                yield ["autorot", *base, *mod]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")


def test_imports_point_down():
    bad = []
    for path in SRC.rglob("*.py"):
        layer = _layer(path)
        if layer in ("__init__", "_jitcache"):
            continue
        for parts in _imports(path):
            if parts[0] == "autorot" and len(parts) > 1:
                target = parts[1].removesuffix(".py")
                allowed = ALLOWED.get(layer)
                leaf_utility = target.startswith("_") and target != "__init__"  # e.g. autorot._jitcache
                if allowed is not None and target != layer and target not in allowed and not leaf_utility:
                    bad.append(f"{path.relative_to(SRC)} imports autorot.{target}")
            homes = THIRD_PARTY_HOME.get(parts[0])
            if homes is not None and layer not in homes:
                bad.append(f"{path.relative_to(SRC)} imports {parts[0]}")
    assert not bad, bad


PUBLIC_API = {
    # the commands' functions (autorot._api) and where the work is done: each wrapper calls one library function
    "load_value": "autorot._api", "solve": "autorot._api", "plan": "autorot._api", "compare": "autorot._api",
    "track": "autorot._api", "simulate": "autorot._api", "hv_diagram": "autorot._api", "sweep": "autorot._api",
    # the 3-DOF model and the vehicle
    "Vehicle": "autorot.vehicle", "VehicleError": "autorot.vehicle", "load_vehicle": "autorot.vehicle",
    "ModelParams": "autorot.model._params", "ModelOptions": "autorot.model._params",
    "rhs": "autorot.model.longitudinal",
    "trim_level": "autorot.model.trim", "trim_autorotation": "autorot.model.trim", "TrimResult": "autorot.model.trim",
    "State": "autorot.model.longitudinal", "Control": "autorot.model.longitudinal",
}  # fmt: skip


def test_public_api_is_pinned():
    assert sorted(autorot.__all__) == sorted(PUBLIC_API)
    # each name is the object defined in its home module (a re-export, not a copy or a placeholder)
    wrong = {name: getattr(autorot, name).__module__ for name in autorot.__all__
             if getattr(autorot, name).__module__ != PUBLIC_API[name]}  # fmt: skip
    assert not wrong, wrong


def test_help_lists_the_commands_functions():
    """``help(autorot)`` shows the module docstring: every function of the top-level API is named there, and
    each has a numpydoc docstring with Parameters (or none to take) and Returns."""
    doc = autorot.__doc__
    for name in ("load_value", "solve", "plan", "compare", "track", "simulate", "hv_diagram", "sweep"):
        assert f":func:`{name}`" in doc, name
        fn_doc = inspect.getdoc(getattr(autorot, name))
        assert "Returns\n-------" in fn_doc and "Parameters\n----------" in fn_doc, name


def test_import_needs_no_optional_dependency():
    """``import autorot`` (and the API's names) load none of the extras: the core installs and runs without them."""
    code = ("import sys, autorot; autorot.plan, autorot.compare, autorot.sweep; "
            "print(sorted(m for m in ('casadi', 'matplotlib', 'dask', 'distributed', 'xarray') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
