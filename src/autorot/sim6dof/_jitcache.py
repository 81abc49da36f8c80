"""Keep numba's on-disk cache consistent across modules.

numba (``cache=True``) re-validates a cached function against the modification time of *its own*
source file only; a compiled caller such as :func:`autorot.sim6dof.dynamics.rhs` inlines callees from
other modules (blades, inflow, airfoil, ...), so editing a callee would silently keep running the old
machine code. On import of :mod:`autorot.sim6dof` this module hashes every source file of the
package and, when the hash differs from the one stored beside the cache, removes this package's
cache files (``*.nbi``, ``*.nbc``) so that everything is recompiled once.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

_HASH_FILE = "_sim6dof_sources.sha256"


def source_hash(package_dir: Path) -> str:
    """SHA-256 of the package's ``.py`` sources and the numba version."""
    h = hashlib.sha256(numba.__version__.encode())
    for p in sorted(package_dir.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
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
