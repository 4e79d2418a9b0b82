"""The output lock: one ``rq run`` per results file at a time.

``OUT.h5.lock`` beside the results file is locked with ``fcntl.flock`` (exclusive, non-blocking)
for the whole run; the kernel releases it when the process ends, however it ends (``kill -9``
included), so a stale lock file never blocks a later run. It is created exclusively
(``O_CREAT | O_EXCL``, no symlink followed), so rq knows the file is its own; an existing file
of that name is taken only when it holds an rq lock's text (or nothing), never truncated
otherwise. It holds its owner: ``pid N on HOST (user U, since TIME)``, for the message a second
run prints. It is not deleted after the run (deleting it would race with a second run that has
just opened it).

The lock file is found by name; a second name of the same file (a hard link, ``ln OUT.h5
B.h5``) has another lock file. So the run also holds a lock on the results file itself, on its
inode: an open-file-description lock (``F_OFD_SETLK``, Linux) on one byte far beyond any data,
which HDF5 never touches and readers never see (HDF5 locks with ``flock``, a separate kind). A
run that finds it held exits 75 like one that finds the lock file held. A new results file, or
a rebuild of a killed run's file, is a new inode: the writer locks it while it still has its
temporary name (:func:`cover_before_rename`, through the lock this process holds,
:func:`held_lock`), so the inode is locked from the moment the results file's name is its;
a second name made of it at that moment (``ln``) cannot be written by a second run.
"""

from __future__ import annotations

import ctypes
import datetime as _dt
import errno
import fcntl
import getpass
import os
import re
import socket
import stat
from pathlib import Path
from types import TracebackType

from railquake_cli.errors import InputError, LockHeld, RailquakeError, RunFailure
from railquake_cli.files import is_disk_full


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
        self._inode_fds: list[int] = []
        self._covered: set[tuple[int, int]] = set()

    def acquire(self) -> OutputLock:
        fd, created = self._open()
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 200, 0).decode("utf-8", errors="replace").strip()
            finally:
                os.close(fd)
            raise self._held(holder) from None
        text = owner_text().encode("utf-8")
        try:  # written, then cut to its length: a write that fails leaves the old text
            os.pwrite(fd, text, 0)
            os.ftruncate(fd, len(text))
        except OSError as exc:
            os.close(fd)
            if created:  # ours, and empty: leave nothing behind
                self.path.unlink(missing_ok=True)
            raise self._cannot(exc) from None
        self._fd = fd
        try:
            info = os.fstat(fd)
            _HELD[(info.st_dev, info.st_ino)] = self
            self.cover(self.results_path)
        except BaseException:
            self.release()
            raise
        return self

    def _open(self) -> tuple[int, bool]:
        """The lock file's descriptor, and whether this call created it."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # created exclusively: a new file is rq's own; no symlink is followed
            return os.open(self.path, _CREATE, 0o644), True
        except FileExistsError:
            pass
        except OSError as exc:
            raise self._cannot(exc) from None
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_NOFOLLOW)
        except OSError as exc:
            if exc.errno == errno.ELOOP:  # a symlink of that name (O_NOFOLLOW)
                raise self._foreign() from None
            raise self._cannot(exc) from None
        try:
            foreign = not stat.S_ISREG(os.fstat(fd).st_mode) or not _is_lock_text(
                os.pread(fd, 4096, 0)
            )
        except OSError:
            foreign = True
        if foreign:  # never truncated: a file rq did not write
            os.close(fd)
            raise self._foreign()
        return fd, False

    def cover(self, path: Path | str) -> None:
        """Also hold the lock on the file ``path`` itself (its inode), so that another name of
        it (a hard link) cannot be written by a second run; LockHeld when a run holds it. A
        missing file, or a system without open-file-description locks, is skipped."""
        if self._fd is None or _OFD_SETLK is None:
            return
        try:  # for writing: a write lock needs it (the run writes the file anyway)
            fd = os.open(path, os.O_RDWR | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            return
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or (info.st_dev, info.st_ino) in self._covered:
            os.close(fd)  # not a file, or held already (by this lock, on another descriptor)
            return
        try:
            # the probe is exclusive (fails while any run holds the byte); held shared, so that
            # HDF5 readers on NFS (whose flock is a whole-file POSIX read lock there) still open
            fcntl.fcntl(fd, _OFD_SETLK, _flock(fcntl.F_WRLCK))
            fcntl.fcntl(fd, _OFD_SETLK, _flock(fcntl.F_RDLCK))
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                raise self._held(_holder_of_inode(path)) from None
            return  # the file system has no such locks: the lock file alone
        self._inode_fds.append(fd)
        self._covered.add((info.st_dev, info.st_ino))

    def _held(self, holder: str) -> LockHeld:
        return LockHeld(
            f"{self.results_path}: another rq run is writing it ({holder or 'unknown holder'}; "
            f"lock {self.path}); wait for it to finish or write elsewhere with -o"
        )

    def _foreign(self) -> InputError:
        return InputError(
            f"{self.path}: a file of that name exists and is not an rq lock file (it would be "
            f"overwritten as the lock of {self.results_path}); move it away or write "
            "elsewhere with -o"
        )

    def _cannot(self, exc: OSError) -> RailquakeError:
        why = exc.strerror or str(exc)
        if is_disk_full(exc):
            return RunFailure(
                f"{self.results_path}: no space left on device (lock file {self.path}: {why}); "
                "free space and rerun"
            )
        return InputError(
            f"{self.results_path}: cannot write there (lock file {self.path}: {why}); write "
            "elsewhere with -o"
        )

    def release(self) -> None:
        for key in [k for k, lock in _HELD.items() if lock is self]:
            del _HELD[key]
        for fd in self._inode_fds:
            os.close(fd)  # releases the inode lock (an open-file-description lock)
        self._inode_fds = []
        self._covered = set()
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


_HELD: dict[tuple[int, int], OutputLock] = {}
"""The locks this process holds, by their lock file's (device, inode): :func:`held_lock`."""


def held_lock(results_path: Path | str) -> OutputLock | None:
    """The :class:`OutputLock` this process holds on ``results_path`` (found by its lock file,
    whatever the spelling of the path), or None."""
    try:
        info = os.stat(lock_path(results_path))
    except OSError:
        return None
    return _HELD.get((info.st_dev, info.st_ino))


def cover_before_rename(results_path: Path | str, new_file: Path | str) -> None:
    """Lock the inode of ``new_file``, written to become ``results_path`` (a new results file or
    a rebuild, under its temporary name, before it is renamed into place), with the lock this
    process holds on ``results_path`` (:func:`held_lock`; none held: nothing to do). Locked
    after the rename, the file would have its name unlocked for a moment, and a hard link made
    then would let a second run write it."""
    lock = held_lock(results_path)
    if lock is not None:
        lock.cover(new_file)


_CREATE = os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
_OFD_SETLK: int | None = getattr(fcntl, "F_OFD_SETLK", None)
_OFD_GETLK: int | None = getattr(fcntl, "F_OFD_GETLK", None)
_INODE_BYTE = 1 << 62
"""The byte of a results file its inode lock covers: far beyond any data HDF5 writes."""


class _Flock(ctypes.Structure):
    """``struct flock`` (Linux)."""

    _fields_ = [
        ("l_type", ctypes.c_short),
        ("l_whence", ctypes.c_short),
        ("l_start", ctypes.c_int64),
        ("l_len", ctypes.c_int64),
        ("l_pid", ctypes.c_int),
    ]


def _flock(kind: int) -> bytes:
    return bytes(_Flock(kind, os.SEEK_SET, _INODE_BYTE, 1, 0))


def owner_text() -> str:
    """What a lock file holds: ``pid N on HOST (user U, since TIME)``."""
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no name for the uid
        user = str(os.getuid())
    since = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    return f"pid {os.getpid()} on {socket.gethostname()} (user {user}, since {since})\n"


def _holder_of_inode(path: Path | str) -> str:
    """Who holds the inode lock of ``path`` (the pid is not known for these locks)."""
    return f"{path} is open for writing by another rq run under another name of the same file"


def inode_locked(path: Path | str) -> bool:
    """Whether a run holds the inode lock of the file ``path`` (:meth:`OutputLock.cover`)."""
    if _OFD_GETLK is None:
        return False
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return False
        got = fcntl.fcntl(fd, _OFD_GETLK, _flock(fcntl.F_WRLCK))
    except OSError:
        return False
    finally:
        os.close(fd)
    return _Flock.from_buffer_copy(got).l_type != fcntl.F_UNLCK


_LOCK_TEXT = re.compile(rb"\Apid \d+ on [^\n]*\n?\Z")


def _is_lock_text(content: bytes) -> bool:
    """Whether ``content`` is what an rq lock file holds: nothing (just created, or a run killed
    before it wrote) or ``pid N on HOST``."""
    return content == b"" or _LOCK_TEXT.match(content) is not None


def is_locked(results_path: Path | str) -> bool:
    """Whether some process holds the lock of ``results_path`` now (an ``rq run`` is writing)."""
    if inode_locked(results_path):
        return True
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
