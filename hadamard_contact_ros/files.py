"""Files that other processes read while they are rewritten: a bag's ``metadata.yaml`` (re-written at every
flush), a run's ``logs/pids.json`` and ``logs/domain_id``."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a concurrent reader sees the old file or the new one, never a
    part: write a sibling temporary file, then :func:`os.replace` it over ``path`` (atomic on POSIX).

    A plain ``write_text`` truncates first, so a test polling ``pids.json`` read ``''`` once, and a
    ``domain_id`` of ``12`` could be read as ``1``. Raises :class:`OSError` whose ``filename`` is ``path``
    (a failed ``write``, e.g. a full disk, names no file of its own); its text is ``cannot write PATH: why``.
    """
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        tmp.write_text(text, encoding='utf8')
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temporary file behind
        raise WriteError(e.errno, e.strerror or str(e), str(path)) from e


class WriteError(OSError):
    """A file that could not be written: ``cannot write PATH: No space left on device``."""

    def __str__(self) -> str:
        return f'cannot write {self.filename}: {self.strerror}'
