"""Keep numba's on-disk cache consistent across modules.

numba (``cache=True``) re-validates a cached function against the modification time of *its own*
source file only; a compiled caller such as :func:`autorot.sim6dof.dynamics.rhs` inlines callees from
other modules (blades, inflow, airfoil, ...), so editing a callee would silently keep running the old
machine code. On import of :mod:`autorot.sim6dof` this module hashes the sources of the compiled
modules (``COMPILED_SOURCES``; a test checks the list is complete) and, when the hash differs from
the one stored beside the cache, removes this package's cache files (``*.nbi``, ``*.nbc``) so that
everything is recompiled once.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

_HASH_FILE = "_sim6dof_sources.sha256"
# modules with compiled functions, or whose constants (IntEnum indices) compiled code bakes in
COMPILED_SOURCES = (
    "airfoil.py", "airframe.py", "blades.py", "dynamics.py", "helicopter.py", "inflow.py", "multibody.py",
    "rigid_body.py", "state.py", "tail_rotor.py",
)  # fmt: skip


def source_hash(package_dir: Path) -> str:
    """SHA-256 of the compiled modules' sources and the numba version."""
    h = hashlib.sha256(numba.__version__.encode())
    for name in COMPILED_SOURCES:
        p = package_dir / name
        h.update(name.encode())
        h.update(p.read_bytes() if p.is_file() else b"")
    return h.hexdigest()


def refresh(package_dir: Path) -> bool:
    """Drop stale cache files of ``package_dir``; returns True when files were removed."""
    cache = package_dir / "__pycache__"
    digest = source_hash(package_dir)
    stamp = cache / _HASH_FILE
    try:
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        removed = False
        if cache.is_dir():
            for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
                f.unlink(missing_ok=True)
                removed = True
        cache.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(".tmp")
        tmp.write_text(digest)
        tmp.replace(stamp)
        return removed
    except OSError:
        # read-only install: numba then uses its user-wide cache, keyed the same way; nothing to do
        return False
