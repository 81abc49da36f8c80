"""Keep numba's on-disk cache consistent across modules.

numba (``cache=True``) re-validates a cached function against the modification time of *its own*
source file only; a compiled caller such as :func:`autorot.sim6dof.dynamics.rhs` inlines callees from
other modules (blades, inflow, airfoil, ...), so editing a callee would silently keep running the old
machine code. On import of a package with compiled code (:mod:`autorot.model`, :mod:`autorot.sim6dof`) this
module hashes the sources of its compiled modules (a test per package checks the list is complete) and, when
the hash differs from the one stored beside the cache, removes that package's cache files (``*.nbi``,
``*.nbc``) so that everything is recompiled once. A leaf utility: it imports nothing from autorot.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

_HASH_FILE = "_compiled_sources.sha256"


def source_hash(package_dir: Path, sources: tuple[str, ...]) -> str:
    """SHA-256 of the compiled modules' sources (file names relative to ``package_dir``) and numba's version."""
    h = hashlib.sha256(numba.__version__.encode())
    for name in sources:
        p = package_dir / name
        h.update(name.encode())
        h.update(p.read_bytes() if p.is_file() else b"")
    return h.hexdigest()


def refresh(package_dir: Path, sources: tuple[str, ...]) -> bool:
    """Drop stale cache files of ``package_dir``; returns True when files were removed."""
    cache = package_dir / "__pycache__"
    digest = source_hash(package_dir, sources)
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
