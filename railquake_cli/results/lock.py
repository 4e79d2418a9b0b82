"""The output lock: one ``rq run`` per results file at a time.

``OUT.h5.lock`` beside the results file is locked with ``fcntl.flock`` (exclusive, non-blocking)
for the whole run; the kernel releases it when the process ends, however it ends (``kill -9``
included), so a stale lock file never blocks a later run. The file holds the holder's pid and
host, for the message. It is not deleted after the run (deleting it would race with a second run
that has just opened it).
"""

from __future__ import annotations

import fcntl
import os
import re
import socket
import stat
from pathlib import Path
from types import TracebackType

from railquake_cli.errors import InputError, LockHeld


def lock_path(results_path: Path | str) -> Path:
    """``OUT.h5`` -> ``OUT.h5.lock``."""
    p = Path(results_path)
    return p.with_name(p.name + ".lock")


class OutputLock:
    """Exclusive lock on a results file (context manager).

    Raises
    ------
    LockHeld
        Another process holds it (CLI exit code 75), naming the holder's pid and host.
    """

    def __init__(self, results_path: Path | str) -> None:
        self.results_path = Path(results_path)
        self.path = lock_path(results_path)
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # a symlink is not followed (it could point at anything); a file of that name that
            # is not an rq lock is never truncated (below)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            raise InputError(
                f"{self.results_path}: cannot write there (lock file {self.path}: "
                f"{exc.strerror or exc}); write elsewhere with -o"
            ) from None
        try:
            foreign = not stat.S_ISREG(os.fstat(fd).st_mode) or not _is_lock_text(
                os.pread(fd, 4096, 0)
            )
        except OSError:
            foreign = True
        if foreign:
            os.close(fd)
            raise InputError(
                f"{self.path}: a file of that name exists and is not an rq lock file (it would be "
                f"overwritten as the lock of {self.results_path}); move it away or write "
                "elsewhere with -o"
            )
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 200, 0).decode("utf-8", errors="replace").strip()
            finally:
                os.close(fd)
            raise LockHeld(
                f"{self.results_path}: another rq run is writing it ({holder or 'unknown holder'}; "
                f"lock {self.path}); wait for it to finish or write elsewhere with -o"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


_LOCK_TEXT = re.compile(rb"\Apid \d+ on [^\n]*\n?\Z")


def _is_lock_text(content: bytes) -> bool:
    """Whether ``content`` is what an rq lock file holds: nothing (just created, or a run killed
    before it wrote) or ``pid N on HOST``."""
    return content == b"" or _LOCK_TEXT.match(content) is not None


def is_locked(results_path: Path | str) -> bool:
    """Whether some process holds the lock of ``results_path`` now (an ``rq run`` is writing)."""
    path = lock_path(results_path)
    if not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)
