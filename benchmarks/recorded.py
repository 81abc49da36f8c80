"""How a benchmark's JSON record names a file it read: relative to the repository when the file is in it, else by
its name alone (a value file solved into a working directory), so that a record says nothing of the machine."""

from __future__ import annotations

from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def recorded_path(path: str | Path) -> str:
    """``path`` as a record shows it: ``src/autorot/data/value-s58.npz``, or ``value-flare.npz`` from elsewhere."""
    p = Path(path).resolve()
    try:
        return p.relative_to(REPOSITORY).as_posix()
    except ValueError:
        return p.name
