"""Writing a file: beside its target, then renamed into place (issue 25).

Every file rq writes for a user (track records, figures, reports, exports, selections, run
files, results files) goes through :func:`beside`: the content is written to a new temporary
file in the target's own folder (created exclusively, so never over anything that exists),
flushed to the disk (``fsync``), and only then renamed over the target (``os.replace``, atomic
within one file system) or, with ``exclusive=True``, linked to the target's name only if that
name is still free. Until the rename the target is untouched: a write that fails (a full disk, a
folder that turned read-only, an interrupt) leaves the old file as it was and removes the
temporary file. A symlink named as the target is followed: the file it points at is replaced,
the link stays.

:func:`write_error` turns the operating system's error into the one line the CLI prints: a full
disk (or quota) is a fault, exit 1 (:class:`~railquake_cli.errors.RunFailure`); a path the user
must change (a read-only folder or file system, no permission, a missing folder) exit 2
(:class:`~railquake_cli.errors.InputError`). This module sits below every layer that writes
files and imports nothing of rq but its error types.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from railquake_cli.errors import InputError, RailquakeError, RunFailure

PathLike = str | os.PathLike[str]

DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT})
"""A full disk or an exhausted quota: a fault (exit 1); freeing space and rerunning helps."""

PATH_ERRNOS = frozenset(
    {
        errno.EACCES,
        errno.EPERM,
        errno.EROFS,
        errno.ENOENT,
        errno.ENOTDIR,
        errno.EISDIR,
        errno.ENAMETOOLONG,
        errno.ELOOP,
    }
)
"""A path the user must change (exit 2): read-only folder or file system, no permission."""

TEMP_MARK = ".rq-tmp-"
"""What the name of every temporary file rq writes beside a target contains."""


def temp_name(target: Path) -> Path:
    """A fresh temporary name beside ``target``: ``.NAME.rq-tmp-PID-RANDOM`` (hidden)."""
    return target.with_name(f".{target.name}{TEMP_MARK}{os.getpid()}-{secrets.token_hex(4)}")


_TEMP_NAME = re.compile(r"\.(?P<target>.+)" + re.escape(TEMP_MARK) + r"\d+-[0-9a-f]{8}")
"""A name :func:`temp_name` makes: ``.NAME.rq-tmp-PID-RANDOM``."""
_OLD_TEMP_SUFFIX = re.compile(r"\.tmp-\d+")
"""What older rq appended to a results file's name for its rebuild: ``NAME.tmp-PID``."""


def temporaries_beside(target: PathLike) -> list[Path]:
    """The temporary files of ``target`` in its folder: ``.NAME.rq-tmp-PID-RANDOM``, which a
    writer killed before its rename leaves (:func:`beside`), and ``NAME.tmp-PID``, an older rq's
    rebuild; sorted. Only names: whether a writer is still at work on one cannot be told from
    here (its PID may be another machine's, on a shared file system), so listing is safe and
    removing is for the writer of ``target`` only, under its lock
    (:func:`remove_temporaries_beside`)."""
    p = Path(target)
    try:
        names = os.listdir(p.parent if str(p.parent) else ".")
    except OSError:
        return []
    found = []
    for name in names:
        m = _TEMP_NAME.fullmatch(name)
        if (m is not None and m.group("target") == p.name) or (
            name.startswith(p.name) and _OLD_TEMP_SUFFIX.fullmatch(name[len(p.name) :])
        ):
            found.append(p.with_name(name))
    return sorted(found)


def temporaries_in(folder: PathLike) -> list[Path]:
    """The temporary files rq's writers left in ``folder``, for any target in it
    (``.NAME.rq-tmp-PID-RANDOM``: figures, track records, reports, exports, results files);
    sorted. Listing only, as :func:`temporaries_beside`: one may belong to a write going on
    now."""
    f = Path(folder)
    try:
        names = os.listdir(f)
    except OSError:
        return []
    return sorted(f / name for name in names if _TEMP_NAME.fullmatch(name))


def remove_temporaries_beside(target: PathLike) -> list[Path]:
    """Remove :func:`temporaries_beside` of ``target`` and return those removed (one that
    cannot be removed is left and not returned). Only for the one writer of ``target``, holding
    its lock (``rq run`` on its results file): the temporaries of that name are then its own,
    left by an earlier run of it that was killed."""
    removed = []
    for tmp in temporaries_beside(target):
        with contextlib.suppress(OSError):
            tmp.unlink()
            removed.append(tmp)
    return removed


def error_errno(exc: BaseException) -> int | None:
    """The errno behind ``exc``: its ``errno`` attribute or, for HDF5's errors, the
    ``errno = N`` in the message."""
    code = getattr(exc, "errno", None)
    if isinstance(code, int):
        return code
    found = re.search(r"errno = (\d+)", str(exc))
    return int(found.group(1)) if found else None


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the quota) is full."""
    return error_errno(exc) in DISK_FULL_ERRNOS or "No space left on device" in str(exc)


def write_error(path: PathLike, exc: BaseException, kept: bool = False) -> RailquakeError:
    """The one-line error for ``path`` that could not be written because of ``exc``.

    A full disk or quota gives :class:`RunFailure` (exit 1); a path the user must change
    :class:`InputError` (exit 2); anything else from the operating system RunFailure. ``kept``:
    an earlier file of that name exists and is left as it was (the message says so).
    """
    code = error_errno(exc)
    why = os.strerror(code) if code is not None else (str(exc).splitlines() or [""])[0]
    old = f"; the existing {path} is kept as it was" if kept else ""
    if is_disk_full(exc):
        return RunFailure(
            f"{path}: no space left on device, nothing written{old}; free space and rerun"
        )
    if code in PATH_ERRNOS:
        return InputError(f"{path}: cannot write there ({why}){old}; write elsewhere")
    return RunFailure(f"{path}: cannot be written ({why}){old}")


def _mode_for(target: Path) -> int:
    """The permission bits the new file gets: the replaced file's, else the umask's default."""
    try:
        return os.stat(target).st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(folder: Path) -> None:
    """Flush a folder's entries (a rename in it) to the disk; best effort (not every file system
    can)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _target(path: PathLike) -> Path:
    p = Path(path)
    return p.resolve() if p.is_symlink() else p


def _link_into_place(tmp: Path, target: Path) -> None:
    """``tmp`` becomes ``target`` only if no file of that name exists (then FileExistsError)."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise
    except OSError as exc:  # a file system without hard links: the name checked, then renamed
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EMLINK, errno.ENOSYS):
            raise
        if os.path.lexists(target):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(target)) from None
        os.replace(tmp, target)
        return
    os.unlink(tmp)


def _tagged(call: Callable[..., Any], target: Path, *args: Any) -> None:
    """``call(*args)``; an OSError it raises names ``target`` (``rq_target``) for the message."""
    try:
        call(*args)
    except OSError as exc:
        exc.rq_target = target  # type: ignore[attr-defined]
        raise


@contextlib.contextmanager
def beside(*paths: PathLike, exclusive: bool = False) -> Iterator[list[Path]]:
    """Temporary files beside ``paths`` (one each, created empty and exclusively); yields their
    paths for the caller to write. On a normal exit each is flushed to the disk and renamed over
    its target, all of them after all were written (so a failure while writing leaves every
    target as it was); on an exception (raised as it is) every temporary file is removed and no
    target is touched. ``exclusive``: a target that exists is never replaced (FileExistsError).
    The OS errors are raised as they are; :func:`write_atomically` turns them into one line."""
    targets = [_target(p) for p in paths]
    temps: list[Path] = []
    try:
        for target in targets:
            tmp = temp_name(target)
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
            temps.append(tmp)
            try:
                os.fchmod(fd, _mode_for(target))
            finally:
                os.close(fd)
        yield list(temps)
        for tmp, target in zip(temps, targets, strict=True):
            _tagged(_fsync, target, tmp)
        for tmp, target in zip(temps, targets, strict=True):
            _tagged(_link_into_place if exclusive else os.replace, target, tmp, target)
        for folder in {t.parent for t in targets}:
            fsync_dir(folder)
    finally:
        for tmp in temps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def write_all_atomically(
    items: Sequence[tuple[PathLike, Callable[[Path], Any]]], *, exclusive: bool = False
) -> list[Path]:
    """Write several files through ``write(tmp)`` each, beside their targets, and rename them
    into place once all are written (:func:`beside`); returns the targets (a symlink's file).
    An OS error (and HDF5's, which carry an errno) becomes :func:`write_error`'s one line naming
    the file."""
    targets = [_target(p) for p, _ in items]
    existed = {t: os.path.lexists(t) for t in targets}
    current = targets[0] if targets else Path()
    try:
        with beside(*targets, exclusive=exclusive) as temps:
            for (_, write), target, tmp in zip(items, targets, temps, strict=True):
                current = target
                write(tmp)
    except FileExistsError as exc:
        where = getattr(exc, "rq_target", current)
        if not exclusive:
            raise write_error(where, exc) from None
        raise InputError(f"{where}: exists; rq never writes over it") from None
    except OSError as exc:
        where = getattr(exc, "rq_target", current)
        raise write_error(where, exc, existed.get(where, False)) from None
    except RuntimeError as exc:  # h5py's failures to flush or close carry the errno in the text
        if error_errno(exc) is None:
            raise
        raise write_error(current, exc, existed.get(current, False)) from None
    return targets


def write_atomically(
    path: PathLike, write: Callable[[Path], Any], *, exclusive: bool = False
) -> Path:
    """Write one file through ``write(tmp)`` beside ``path`` and rename it into place
    (:func:`write_all_atomically`); returns ``path``."""
    return write_all_atomically([(path, write)], exclusive=exclusive)[0]


def write_text_atomically(path: PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` (line ends as they are in it) beside ``path`` and rename it into place."""
    data = text.encode(encoding)
    return write_atomically(path, lambda tmp: tmp.write_bytes(data))


def save_figure(fig: Any, path: PathLike, dpi: float | None = None) -> Path:
    """Save a matplotlib figure as ``path`` (the format from its extension; none: matplotlib's
    default, appended to the name as matplotlib does) beside it and renamed into place; returns
    the file written."""
    p = Path(path)
    fmt = p.suffix[1:].lower()
    if not fmt:
        import matplotlib

        fmt = str(matplotlib.rcParams["savefig.format"])
        p = p.with_name(f"{p.name}.{fmt}")
    kwargs: dict[str, Any] = {"format": fmt}
    if dpi is not None:
        kwargs["dpi"] = dpi
    return write_atomically(p, lambda tmp: fig.savefig(tmp, **kwargs))


def check_can_create(folder: PathLike, for_path: PathLike) -> None:
    """Raise :func:`write_error`'s one line for ``for_path`` unless a new file can be created
    in ``folder`` now (a temporary one is created and removed): a read-only folder or file
    system is found before any work is done."""
    target = Path(for_path)
    probe = temp_name(Path(folder) / target.name)
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    except OSError as exc:
        raise write_error(target, exc, os.path.lexists(target)) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def text_writer(text: str) -> Callable[[Path], None]:
    """A writer for :func:`write_all_atomically` that writes ``text`` as UTF-8."""
    data = text.encode("utf-8")

    def write(tmp: Path) -> None:
        tmp.write_bytes(data)

    return write
