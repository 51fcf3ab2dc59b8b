"""Files that other processes read while they are rewritten: a bag's ``metadata.yaml`` (re-written at every
flush), a run's ``logs/pids.json`` and ``logs/domain_id``."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a concurrent reader sees the old file or the new one, never a
    part: write a sibling temporary file, then :func:`os.replace` it over ``path`` (atomic on POSIX).

    A plain ``write_text`` truncates first, so a test polling ``pids.json`` read ``''`` once, and a
    ``domain_id`` of ``12`` could be read as ``1``. Raises :class:`OSError` (callers say what to fix).
    """
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        tmp.write_text(text, encoding='utf8')
    except OSError:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temporary file behind
        raise
    os.replace(tmp, path)
