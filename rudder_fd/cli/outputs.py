"""Outputs are checked before any work: a wrong ``--out`` costs one line, not a training run."""
from __future__ import annotations

import tempfile
from pathlib import Path

from rudder_fd.errors import RudderFdError


class OutputError(RudderFdError):
    """An output path cannot be written (under a file, on a read-only file system, no permission)."""


def _writable_ancestor(path: Path, option: str) -> None:
    """The nearest existing ancestor of ``path`` must be a directory that accepts a new file."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f'{option} {path}: {parent} is a file, not a directory')
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise OutputError(f'{option} {path}: cannot write in {parent}: {exc.strerror or exc}') from None


def check_output_dir(path: Path, option: str = '--out', *, may_exist: bool = True) -> None:
    """Raise OutputError unless ``path`` is, or can be made, a writable directory."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f'{option} {path}: is a file, not a directory')
        if not may_exist:
            return            # the writer names the existing directory itself
        try:
            with tempfile.TemporaryFile(dir=path):
                pass
        except OSError as exc:
            raise OutputError(f'{option} {path}: cannot write in it: {exc.strerror or exc}') from None
        return
    _writable_ancestor(path, option)


def check_output_file(path: Path, option: str = '--out', *, suffix: str | None = None) -> None:
    """Raise OutputError unless a file (named ``*suffix`` if given) can be written at ``path``."""
    path = Path(path)
    if suffix is not None and path.suffix != suffix:
        raise OutputError(f"{option} {path}: must end in '{suffix}'")
    if path.is_dir():
        raise OutputError(f'{option} {path}: is a directory, not a file')
    _writable_ancestor(path, option)
