"""numba re-validates a cached function against its own file only; each package's guard must hash every module
that holds compiled code (or enum constants compiled code uses)."""

import re
from pathlib import Path

import pytest

import autorot.model
import autorot.sim6dof

PATTERN = re.compile(r"^(@njit|@numba\.njit|@register_jitable|class \w+\(IntEnum\))", re.MULTILINE)


@pytest.mark.parametrize("package", [autorot.model, autorot.sim6dof])
def test_jit_cache_guard_covers_every_compiled_module(package):
    pkg = Path(package.__file__).parent
    compiled = {p.name for p in pkg.glob("*.py") if PATTERN.search(p.read_text())}
    assert compiled and compiled <= set(package.COMPILED_SOURCES)


def test_refresh_drops_stale_cache(tmp_path):
    from autorot import _jitcache

    (tmp_path / "m.py").write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "m.f-1.py311.nbi").write_text("stale")
    assert _jitcache.refresh(tmp_path, ("m.py",))  # no stamp yet: cleared
    (cache / "m.f-1.py311.nbi").write_text("fresh")
    assert not _jitcache.refresh(tmp_path, ("m.py",))  # unchanged source: kept
    (tmp_path / "m.py").write_text("x = 2\n")
    assert _jitcache.refresh(tmp_path, ("m.py",)) and not (cache / "m.f-1.py311.nbi").exists()
