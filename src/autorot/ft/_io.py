"""Files of function trains: versioned .npz, written atomically, read without pickle (design.md rule 12)."""

from __future__ import annotations

import contextlib
import os
import tempfile
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["FORMAT", "FTFileError", "read_npz", "write_npz_atomic"]

FORMAT = "autorot-ft/1"
"""Format tag stored in every array set; bump the number when the layout changes."""


class FTFileError(ValueError):
    """A function-train file or array set is corrupt, truncated, of another format, or inconsistent."""


def write_npz_atomic(path: str | os.PathLike[str], arrays: Mapping[str, NDArray]) -> Path:
    """Write ``arrays`` as an uncompressed .npz at ``path`` through a temporary file in the same folder.

    ``os.replace`` is atomic on POSIX and Windows when source and target are on one file system, which the
    same-folder temporary guarantees: a reader sees the old file or the new one, never a partial write.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a value function is a shareable artefact
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return target


def read_npz(path: str | os.PathLike[str]) -> dict[str, NDArray]:
    """All arrays of an .npz file, loaded eagerly with ``allow_pickle=False``.

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    FTFileError
        If the file is not a readable .npz (truncated, corrupted, pickled content), naming the file.
    """
    p = Path(path)
    try:
        # our own file handle: np.load leaks its handle when the zip directory is unreadable
        with open(p, "rb") as fh:
            z = np.load(fh, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise FTFileError(f"{p}: a single .npy array, not a function-train .npz archive")
            with z:
                return {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise
    except FTFileError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        raise FTFileError(f"{p}: corrupt or truncated function-train file ({type(e).__name__}: {e})") from e
