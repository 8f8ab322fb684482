"""Atomic file writes: write beside the target, then rename, so no reader ever sees half a file.

A temporary file is named ``.<target name>.<pid>.<random>.tmp``. A process killed while writing cannot remove
its own; the next write of the same target removes every such file whose process is gone, so killed
writers leave nothing behind for ever (on one host: the process ids are local).
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


def process_alive(pid: int) -> bool:
    """Whether a process with this id exists on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(target: str | Path) -> list[Path]:
    """Remove the temporary files of ``target`` left by writers that are no longer running.

    Returns
    -------
    list of Path
        The files removed.
    """
    target = Path(target)
    removed = []
    for candidate in target.parent.glob(f".{target.name}.*.tmp"):
        owner = candidate.name[len(target.name) + 2:].split(".", 1)[0]
        if owner.isdigit() and (int(owner) == os.getpid() or process_alive(int(owner))):
            continue
        candidate.unlink(missing_ok=True)
        removed.append(candidate)
    return removed


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success rename it onto ``target``.

    On any exception the temporary file is removed and ``target`` is left as it was; temporaries of the same
    target left by killed writers are removed first (`remove_stale_temporaries`).
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
