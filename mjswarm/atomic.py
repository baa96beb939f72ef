"""Files that are complete or absent, and JSON that parses strictly: the one writer of each.

A file is written under a temporary name beside it and renamed into place (``os.replace``, atomic on
POSIX), so a reader, or a run killed mid-write, never sees it half-written. The temporary name carries
the process id (``.NAME.PID.tmp``; ``NAME.PID.tmp`` where a caller keeps it visible), so concurrent
writers of one path never share a temporary file; a failed write removes its temporary file and
re-raises. Files written over a long time (videos) take a unique temporary name instead
(``PartialFile``).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def temp_path(path: Path, hidden: bool = True) -> Path:
    """The per-process temporary name beside ``path``: ``.NAME.PID.tmp`` (``NAME.PID.tmp`` unless ``hidden``)."""
    return path.with_name(f"{'.' if hidden else ''}{path.name}.{os.getpid()}.tmp")


@contextmanager
def replacing(path: str | Path, hidden: bool = True) -> Iterator[Path]:
    """``with replacing(path) as tmp:`` write ``tmp``; when the block ends it replaces ``path``. When the block
    (or the rename) raises, ``tmp`` is removed and the error goes on."""
    path = Path(path)
    tmp = temp_path(path, hidden)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str, *, hidden: bool = True, fsync: bool = False,
                      newline: str | None = None) -> None:
    """Write ``text`` to ``path`` atomically (``newline`` as for ``open``); ``fsync``: flushed to the disk before
    the rename, so the new content survives a crash of the machine as well."""
    with replacing(path, hidden) as tmp, open(tmp, "w", newline=newline) as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())


class PartialFile:
    """A file written over a long time under a unique temporary name beside ``path``
    (``.STEM.XXXXXXXX<suffix>``, created empty), then moved into place by ``commit`` or removed by
    ``discard``. ``suffix`` keeps the extension that writers such as ffmpeg choose a format by."""

    def __init__(self, path: Path, suffix: str) -> None:
        self.path = path
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> Path:
        """Give the file a normal file's mode (mkstemp makes it 0600) and rename it into place."""
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)
        os.replace(self.tmp, self.path)
        return self.path

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)


def json_safe(value: Any, finite: Callable[[float], Any] | None = None) -> Any:
    """``value`` for strict JSON (``json.dumps(..., allow_nan=False)``): NaN and inf become None, mapping keys
    strings and tuples lists, recursively; ``finite`` maps every other float (e.g. rounds it)."""
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return value if finite is None else finite(value)
    if isinstance(value, dict):
        return {str(k): json_safe(v, finite) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v, finite) for v in value]
    return value
