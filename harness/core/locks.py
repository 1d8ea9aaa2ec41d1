"""Exclusive advisory locks on the directories the harness writes: a run directory, a sweep
directory, a demos store.

The lock is ``flock`` on the directory itself, so it adds no file to the tree and the operating
system releases it when the holder exits, however it dies (SIGKILL included): no stale lock is
ever left to clean up. A second writer is refused with the holder's pid, which Linux lists in
``/proc/locks`` (elsewhere the message says "another process"): at once, or after waiting up to
``wait_s`` for the holder to finish (a demonstration fetch, which two runs started together both
need, waits; a run, sweep or study directory refuses at once). Where the file system
cannot lock a directory (NFS emulates ``flock`` with write locks), an empty ``.lock`` file in it
is locked instead.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from harness.core.errors import HarnessError
from harness.core.files import remove_stale_temporaries

FALLBACK_FILE = ".lock"
"""the file locked instead where a directory cannot be (NFS)"""
POLL_S = 0.1
"""how often a waiting writer tries the lock again"""


class LockedError(HarnessError):
    """A directory another process is writing."""


def lock_holder(fd: int) -> int | None:
    """The pid holding a flock on the file ``fd`` refers to, from ``/proc/locks`` (Linux)."""
    st = os.fstat(fd)
    inode = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    try:
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        # "1: FLOCK  ADVISORY  WRITE 12345 00:2a:67890 0 EOF"
        parts = line.split()
        if len(parts) >= 6 and parts[1] in ("FLOCK", "POSIX") and parts[5] == inode and parts[4].isdigit():
            return int(parts[4])
    return None


class DirectoryLock:
    """An exclusive lock on ``directory`` (which must exist) while this object holds it."""

    def __init__(self, directory: Path | str, what: str):
        self.directory, self.what = Path(directory), what
        self._fd: int | None = None

    def acquire(self, wait_s: float = 0.0, on_wait: Callable[[str], None] | None = None) -> DirectoryLock:
        """Take the lock, trying again every ``POLL_S`` for up to ``wait_s`` while another
        process holds it; ``on_wait`` is told once, when the waiting starts."""
        deadline = time.monotonic() + wait_s
        told = False
        while True:
            self._fd, holder = self._try_lock()
            if self._fd is not None:
                return self
            by = f"process {holder}" if holder is not None else "another process"
            if time.monotonic() >= deadline:
                waited = f" (waited {wait_s:g} s)" if wait_s > 0 else ""
                raise LockedError(f"{self.what} {self.directory} is in use by {by}{waited}; wait for it "
                                  "to end (or stop it) before writing there")
            if on_wait is not None and not told:
                on_wait(f"{self.what} {self.directory} is in use by {by}; waiting up to {wait_s:g} s for it")
                told = True
            time.sleep(POLL_S)

    def _try_lock(self) -> tuple[int | None, int | None]:
        """(a descriptor holding the lock, None), or (None, the holder's pid if known)."""
        fd = os.open(self.directory, os.O_RDONLY | os.O_DIRECTORY)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise
            except OSError:  # NFS emulates flock by a write lock, which a directory cannot take
                os.close(fd)
                fd = os.open(self.directory / FALLBACK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = lock_holder(fd)
            os.close(fd)
            return None, holder
        return fd, None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __del__(self) -> None:
        self.release()


@contextlib.contextmanager
def locked(directory: Path | str, what: str, wait_s: float = 0.0,
           on_wait: Callable[[str], None] | None = None) -> Iterator[None]:
    """Hold ``directory``'s lock for the block (waiting up to ``wait_s`` for another holder to
    let go, telling ``on_wait``); a directory that does not exist yet is created
    for it (with its parents) and removed again if the block fails leaving it empty. The hidden temporary files a
    killed writer left in it and its folders are removed first."""
    directory = Path(directory)
    created = [d for d in (directory, *directory.parents) if not d.exists()]  # deepest first
    directory.mkdir(parents=True, exist_ok=True)
    lock = DirectoryLock(directory, what)
    try:
        lock.acquire(wait_s, on_wait)
        for folder in (directory, *(p for p in directory.iterdir() if p.is_dir())):
            remove_stale_temporaries(folder)  # a killed writer's (a download's, a sweep.json's)
        yield
    except BaseException:
        for folder in created:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if still empty
        raise
    finally:
        lock.release()
