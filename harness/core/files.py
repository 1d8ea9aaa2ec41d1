"""Writing files so that a crash never leaves a half-written one."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

from harness.core.errors import HarnessError, shown

TEMPORARY_EXTRA = len("..") + 8 + len(".tmp")
"""what ``atomic_output``'s temporary file adds to a name: ``.{name}.{8 random}.tmp``"""


@contextlib.contextmanager
def atomic_output(path: Path) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through: a unique hidden temporary file beside it,
    fsynced and renamed into place when the block ends normally, removed if it raises. Readers
    see the old file or the new one, never a part of either."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        tmp.chmod(0o644)  # mkstemp makes it 0600
        os.replace(tmp, path)
    except OSError as e:
        if e.filename is not None:
            raise
        raise OSError(e.errno, e.strerror, str(path)) from e  # a full disk, named by the file it stopped
    finally:
        tmp.unlink(missing_ok=True)


def check_creatable(path: Path, what: str, file: bool = True) -> None:
    """Refuse, before anything is created, a path the file system cannot hold: a name longer than
    its NAME_MAX (a ``file``'s with room for ``atomic_output``'s temporary file) or a path longer
    than PATH_MAX. Creating the parents first and failing on the last name would leave them behind."""
    path = Path(path).absolute()
    extra = TEMPORARY_EXTRA if file else 0
    size = len(os.fsencode(str(path))) + TEMPORARY_EXTRA
    path_max = os.pathconf(path.anchor, "PC_PATH_MAX")
    if size >= path_max:
        raise HarnessError(f"{what} {shown(str(path))}: the path is too long for this file system "
                           f"({size} bytes with a temporary file's name, at most {path_max - 1})")
    folder = Path(path.anchor)  # the deepest folder that exists: its file system sets NAME_MAX
    for prefix in [*reversed(path.parents[:-1]), path]:
        room = os.pathconf(folder, "PC_NAME_MAX") - (extra if prefix == path else 0)
        if len(os.fsencode(prefix.name)) > room:
            raise HarnessError(f"{what} {shown(str(path))}: the name {shown(prefix.name)} has "
                               f"{len(os.fsencode(prefix.name))} bytes, more than the {room} this file system "
                               "allows there")
        if prefix.is_dir():
            folder = prefix


def atomic_write_bytes(path: Path, data: bytes) -> None:
    with atomic_output(path) as f:
        f.write(data)


class _KeptWriteError:
    """A file for ``torch.save`` that keeps the ``OSError`` of a failed write: torch reports a
    full disk or a file-size limit only as "unexpected pos N vs M"."""

    def __init__(self, f: BinaryIO):
        self.f = f
        self.error: OSError | None = None

    def write(self, data: bytes) -> int:
        try:
            return self.f.write(data)
        except OSError as e:
            self.error = e
            raise

    def flush(self) -> None:
        try:
            self.f.flush()
        except OSError as e:
            self.error = e
            raise


def atomic_torch_save(obj: Any, path: Path) -> None:
    import torch

    # Streamed into the file: serialising into memory first held two more copies of a
    # checkpoint (a full 1M-transition Ant buffer: +0.55 GiB of peak RSS, BENCHMARKS.md).
    with atomic_output(path) as f:
        writer = _KeptWriteError(f)
        try:
            torch.save(obj, writer)
        except RuntimeError as e:
            if writer.error is None:
                raise
            raise writer.error from e


def remove_stale_temporaries(directory: Path) -> None:
    """Remove the hidden temporary files ``atomic_output`` leaves when its writer is killed
    mid-write. Call it only while holding the directory's lock (``harness.core.locks``): then no
    live writer can own one."""
    for tmp in Path(directory).glob(".*.tmp"):
        if tmp.is_file():
            tmp.unlink(missing_ok=True)
