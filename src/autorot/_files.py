"""File helpers shared by every layer that writes files: atomic writes, and output paths checked before work."""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

__all__ = ["OutputPathError", "atomic_path", "check_output_path", "readable_mode"]


class OutputPathError(OSError):
    """An output file cannot be written where the user asked; the message names the user's path."""

    def __str__(self) -> str:  # the message alone, without OSError's "[Errno n]"
        return str(self.strerror)


def readable_mode() -> int:
    """0o666 less the process umask: the mode a plain ``open(path, "w")`` gives (``mkstemp`` makes 0o600).

    Atomic writers create a temporary file with ``tempfile.mkstemp`` and rename it into place; without this
    the result would be readable by its owner only.
    """
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[str]:
    """Yield a temporary file name in ``path``'s folder; on success it is renamed onto ``path`` (readable as a
    plain write would make it), on any error removed, so that ``path`` is never left half-written.

    A file-system error (no such folder, no permission, disk full) is raised as :class:`OutputPathError`
    naming ``path``, not the temporary file.
    """
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=_folder(path))
    except OSError as exc:
        raise OutputPathError(exc.errno, f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        try:
            yield tmp
            os.chmod(tmp, readable_mode())
            os.replace(tmp, path)
        except OSError as exc:
            if isinstance(exc, OutputPathError):
                raise
            raise OutputPathError(exc.errno, f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def check_output_path(path: str | os.PathLike, suffixes: Iterable[str], *, what: str = "output file") -> Path:
    """``path`` as a Path if a file can be written there, else one :class:`OutputPathError` line naming it.

    Checked, without leaving anything behind: the suffix is one of ``suffixes`` (case-insensitive, with the
    dot), the path is not a folder, its folder exists and is a folder, and a file can be created in it (tried
    with a temporary file, removed at once: permission bits alone do not tell, e.g. for root or on /proc).
    """
    p = Path(path)
    allowed = tuple(s.lower() for s in suffixes)
    if str(path).strip() == "":
        raise OutputPathError(errno.EINVAL, f"{what} '{path}': an empty name")
    if p.suffix.lower() not in allowed:
        raise OutputPathError(errno.EINVAL, f"{what} {p}: the suffix must be {' or '.join(allowed)} (the formats "
                              f"written here), got {p.suffix or 'none'!r}")  # fmt: skip
    if p.is_dir():
        raise OutputPathError(errno.EISDIR, f"{what} {p} is a folder, not a file name")
    folder = _folder(p)
    if not folder.exists():
        raise OutputPathError(errno.ENOENT, f"{what} {p}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputPathError(errno.ENOTDIR, f"{what} {p}: {folder} is not a folder")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(errno.EACCES, f"{what} {p} exists and is not writable")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise OutputPathError(exc.errno, f"{what} {p}: cannot create a file in {folder} "
                              f"({exc.strerror or exc})") from None  # fmt: skip
    os.close(fd)
    os.unlink(probe)
    return p
