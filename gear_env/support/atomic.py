"""Output directories of ``spurgear``: written whole or not at all, never over a stranger.

The guarantees (see docs/reliability.md):

- An output directory appears complete, by one rename of a temporary sibling
  ``.NAME.tmp-PID-XXXX``; a failed or interrupted run leaves ``NAME`` as it was.
- A completed directory carries the marker file :data:`MARKER` (JSON: program, command,
  version). Only a completed run of the *same command* may be replaced, and only
  when the caller asks (``replace=True``: ``--force`` / ``--overwrite``). A regular file,
  a user's folder or another command's run is never replaced, even if it appears while
  the run is going: the final rename cannot overwrite (``renameat2(RENAME_NOREPLACE)``
  on Linux, a check under the lock elsewhere).
- One run at a time per target: an exclusive ``flock`` on ``.NAME.lock`` beside it, held
  for the whole run; a second run to the same target is refused at once.
- Temporaries of runs that died (SIGKILL) are recognised by :data:`TMP_MARKER` and a
  dead PID, and removed by the next run to the same target. Nothing else is deleted.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from gear_env.support.validation import InputError
from gear_env.support.version import __version__

__all__ = [
    "MARKER",
    "TMP_MARKER",
    "OutputError",
    "OutputExistsError",
    "TargetLock",
    "atomic_directory",
    "is_completed_run",
    "prepare_output",
    "read_marker",
    "results_directory",
    "write_marker",
]

#: File in every completed output directory (JSON).
MARKER = ".spurgear-run.json"
#: File in every temporary directory while it is written (JSON: the writer's PID).
TMP_MARKER = ".spurgear-tmp.json"
_PROGRAM = "gear_env"


class OutputError(InputError):
    """An output path cannot be used (exists, is not ours, locked, not writable)."""


class OutputExistsError(OutputError, FileExistsError):
    """The output path exists and may not be replaced."""


def read_marker(directory: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The marker of a completed run in ``directory``, or None if there is none."""
    path = Path(directory) / MARKER
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("program") != _PROGRAM:
        return None
    return data


def is_completed_run(directory: str | os.PathLike[str], command: str) -> bool:
    """True if ``directory`` is a real directory holding a completed run of ``command``."""
    directory = Path(directory)
    if directory.is_symlink() or not directory.is_dir():
        return False
    marker = read_marker(directory)
    return marker is not None and marker.get("command") == command


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _clean_stale(target: Path) -> list[Path]:
    """Remove temporaries of ``target`` whose writer is dead; returns what was removed."""
    removed = []
    for tmp in target.parent.glob(f".{target.name}.tmp-*"):
        try:
            info = json.loads((tmp / TMP_MARKER).read_text())
            pid = int(info["pid"])
        except (OSError, ValueError, KeyError, TypeError):
            continue  # not ours: leave it
        if info.get("program") == _PROGRAM and not _pid_alive(pid):
            shutil.rmtree(tmp, ignore_errors=True)
            removed.append(tmp)
    return removed


class TargetLock:
    """Exclusive, non-blocking lock on an output target (``.NAME.lock`` beside it).

    Held by an open file descriptor, so the kernel releases it when the process dies
    however it dies. Raises :class:`OutputError` if another process holds it.
    """

    def __init__(self, target: str | os.PathLike[str]):
        self.target = Path(target)
        self.path = self.target.parent / f".{self.target.name}.lock"
        self._fd: int | None = None

    def acquire(self) -> TargetLock:
        import fcntl

        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"cannot write beside {self.target}: {exc.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputError(
                    f"another spurgear run is writing {self.target} (lock {self.path.name}); "
                    "wait for it or choose another --out"
                ) from None
            # The holder before us may have unlinked the file after we opened it: lock
            # the file that is at the path now, not an orphan.
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.write(fd, f"{os.getpid()}\n".encode())
                self._fd = fd
                return self
            os.close(fd)

    def release(self) -> None:
        if self._fd is not None:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> TargetLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst``; ``FileExistsError`` if ``dst`` exists (even empty)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        renameat2 = None
    if renameat2 is not None:
        at_fdcwd, rename_noreplace = -100, 1
        rc = renameat2(at_fdcwd, os.fsencode(src), at_fdcwd, os.fsencode(dst), rename_noreplace)
        if rc == 0:
            return
        err = ctypes.get_errno()
        if err in (errno.EEXIST, errno.ENOTEMPTY):
            raise FileExistsError(err, os.strerror(err), str(dst))
        if err not in (errno.EINVAL, errno.ENOSYS):  # filesystem without the flag
            raise OSError(err, os.strerror(err), str(dst))
    if os.path.lexists(dst):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
    os.rename(src, dst)


def _refusal(target: Path, command: str, replace: bool) -> str | None:
    """Why ``target`` may not be written now, or None (the hint names a flag only where
    the flag would help)."""
    if not os.path.lexists(target):
        return None
    if is_completed_run(target, command):
        if replace:
            return None
        return (
            f"{target} exists: a completed `spurgear {command}` run; pass --force to replace "
            "it (in Python: overwrite=True to Simulation.save, force=True to reproduce)"
        )
    if target.is_symlink() or not target.is_dir():
        return f"{target} exists and is not a directory; choose another --out"
    return (
        f"{target} exists and is not a completed `spurgear {command}` run (no {MARKER}); "
        "refusing to mix a new run into it (--force replaces only such runs): move it "
        "away or choose another --out"
    )


def prepare_output(target: str | os.PathLike[str], command: str, replace: bool = False) -> Path:
    """Check ``target`` before any work: refuse it now rather than after the run.

    Creates the parent directory and checks that it is writable. Raises
    :class:`OutputError` naming ``target``.
    """
    target = Path(target)
    reason = _refusal(target, command, replace)
    if reason is not None:
        raise OutputExistsError(reason)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the parent of {target}: {exc.strerror}") from None
    # A real probe (os.access says yes to root even on a read-only file system).
    try:
        os.rmdir(tempfile.mkdtemp(prefix=f".{target.name}.probe-", dir=target.parent))
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    return target


@contextmanager
def atomic_directory(
    target: str | os.PathLike[str], replace: bool = False, command: str = "simulate"
) -> Iterator[Path]:
    """Yield a temporary sibling of ``target`` to write into; rename it into place at the end.

    Parameters
    ----------
    target : path
        The directory to produce.
    replace : bool
        Allow replacing a completed run of the same ``command`` (anything else is
        refused). The old run is moved aside and removed only once the new one is in place.
    command : str
        The ``spurgear`` command writing it; recorded in the marker.

    Raises
    ------
    OutputError
        Before any work, if ``target`` may not be written or another run holds it; at
        the end, if something else appeared at ``target`` during the run (the new output
        is then discarded and what appeared is left alone).
    """
    target = prepare_output(target, command, replace)
    with TargetLock(target):
        _clean_stale(target)
        reason = _refusal(target, command, replace)  # again, under the lock
        if reason is not None:
            raise OutputExistsError(reason)
        try:
            tmp = Path(
                tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=target.parent)
            )
        except OSError as exc:
            raise OutputError(f"cannot write {target}: {exc.strerror}") from None
        stamp = {"program": _PROGRAM, "pid": os.getpid(), "command": command}
        (tmp / TMP_MARKER).write_text(json.dumps(stamp) + "\n")
        try:
            yield tmp
            # No time stamp: reruns stay byte-identical, marker included.
            write_marker(tmp, command)
            (tmp / TMP_MARKER).unlink()
            _commit(tmp, target, command, replace)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise


def _commit(tmp: Path, target: Path, command: str, replace: bool) -> None:
    reason = _refusal(target, command, replace)
    if reason is not None:
        raise OutputExistsError(
            f"{reason} (it appeared during the run; the new output was discarded)"
        )
    old = None
    if os.path.lexists(target):  # a completed run of this command, replace asked
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        target.rename(old / target.name)
    try:
        _rename_noreplace(tmp, target)
    except FileExistsError:
        if old is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            # Put the old run back only if the place is still free; else keep it aside.
            try:
                _rename_noreplace(old / target.name, target)
                old.rmdir()
            except OSError:
                pass
        raise OutputExistsError(
            f"{target} appeared during the run and is not ours; the new output was discarded"
        ) from None
    if old is not None:
        shutil.rmtree(old)


@contextmanager
def results_directory(
    directory: str | os.PathLike[str],
    command: str,
    accept: tuple[str, ...] = ("evaluate", "train"),
    replace: bool = False,
) -> Iterator[Callable[[str, str | bytes | Callable[[Path], object]], Path]]:
    """A directory that collects result files; yields ``write(name, data)``.

    A directory that does not exist is created with the marker of ``command``, and so
    are the parents the call creates. Each
    file is written atomically (a temporary file, then a rename). A new file may be
    added to any directory, but an existing file is replaced only when ``replace`` is
    True (the command's ``--force``) and in a directory whose marker names one of
    ``accept`` (a folder of someone else's keeps its files). The directory is locked
    while the block runs.

    ``data`` is text, bytes, or a function that writes the file at the path it is given
    (for example ``fig.savefig``).
    """
    directory = Path(directory)
    if os.path.lexists(directory) and not directory.is_dir():
        raise OutputExistsError(f"{directory} exists and is not a directory")
    # Parents this call creates are spurgear's too: mark them, so that a later run may
    # replace the files it writes there (a summary beside per-task folders).
    created = [d for d in directory.parents if not os.path.lexists(d)]
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the parent of {directory}: {exc.strerror}") from None
    for parent in reversed(created):
        if read_marker(parent) is None:
            write_marker(parent, command)
    with TargetLock(directory):
        if not directory.exists():
            try:
                directory.mkdir()
            except OSError as exc:
                raise OutputError(f"cannot create {directory}: {exc.strerror}") from None
            write_marker(directory, command)
        marker = read_marker(directory)
        ours = marker is not None and marker.get("command") in accept

        def write(name: str, data: str | bytes | Callable[[Path], object]) -> Path:
            path = directory / name
            if os.path.lexists(path) and not ours:
                raise OutputExistsError(
                    f"{path} exists in a folder spurgear did not make (no {MARKER}); "
                    "refusing to replace it: choose another --out"
                )
            if os.path.lexists(path) and not replace:
                raise OutputExistsError(
                    f"{path} exists: pass --force to replace it, or choose another --out"
                )
            tmp = directory / f".{name}.tmp-{os.getpid()}{Path(name).suffix}"
            try:
                if isinstance(data, str):
                    tmp.write_text(data)
                elif isinstance(data, bytes):
                    tmp.write_bytes(data)
                else:
                    data(tmp)
                os.replace(tmp, path)
            except BaseException:
                tmp.unlink(missing_ok=True)
                raise
            return path

        yield write


def write_marker(directory: Path, command: str, status: str | None = None) -> None:
    """Write the marker of ``command`` into ``directory`` (replaced in one rename).

    ``status`` (``running``/``complete``) is for outputs written as they go (a training
    run, a sweep); a whole-or-nothing output has none. No time stamp: reruns stay
    byte-identical.
    """
    marker = {"program": _PROGRAM, "command": command, "version": __version__}
    if status is not None:
        marker["status"] = status
    tmp = directory / f"{MARKER}.tmp"
    tmp.write_text(json.dumps(marker, indent=2) + "\n")
    tmp.replace(directory / MARKER)
