"""The one writer of every file the package writes, and of a command's result on stdout.

The rule, for pictures, maps, knowledge files, recordings, reports and figures alike:

* :func:`check_destination` before any work: the folder exists and can be written, the
  name is not a folder, its extension is one the format takes, and it is none of the run's
  inputs (a picture never replaces the map it pictures).
* :func:`replacing` (and :func:`write_bytes`, :func:`write_text`, :func:`write_files`,
  :func:`save_figure`) writes to a temporary file in the same folder, checks every write,
  flushes and fsyncs it, and renames it over the old file only when it is complete.  A
  write that fails (a full disk, an I/O error, a file-size limit) raises
  :class:`OutputError` and leaves the old file as it was.  A set of files written together
  (a ROS map's YAML and its image) is renamed into place only when every one is complete.
* A destination that exists and is not a regular file (``/dev/null``, ``/dev/full``, a
  FIFO) cannot be renamed over: it is written in place, every write checked, so a device
  that refuses the bytes is reported, not taken for success.

:class:`OutputError` is an :class:`~dplusplus.errors.InputError`: the command line turns
it into one line on stderr and exit 2.  :func:`check_stdout` and :func:`finish_stdout`
do the same for a command's result on the standard output (closed, or full).
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import stat
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import InputError, quote

#: The name a recording's file has while it is written, beside the final name
#: (``run.mcap`` is written as ``run.partial.mcap``, renamed when the run ends).
PARTIAL_INFIX = ".partial"


class OutputError(InputError):
    """An output that cannot be written: refused before the run, or a write that failed."""


class CutOffWarning(UserWarning):
    """A file read back that was cut off (a recording whose run was killed or whose disk
    filled): what it holds up to its last whole part was read."""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _is_special(path: Path) -> bool:
    """An existing destination that is not a regular file (a device, a FIFO, a socket)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def _same(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_destination(
    path: str | os.PathLike[str],
    what: str,
    suffixes: Sequence[str] = (),
    *,
    inputs: Iterable[tuple[str, str | os.PathLike[str] | None]] = (),
    beside: Sequence[str] = (),
    kind: str = "",
) -> Path:
    """Refuse, before any work, a destination the writer could not write as asked.

    Parameters
    ----------
    path : str or path-like
        The file to be written.
    what : str
        The option or function that names it (``"--png"``), for the message.
    suffixes : sequence of str
        The extensions the format takes (``(".png",)``), lower case; empty: any.
        A device or FIFO that exists (``/dev/null``) is taken whatever its name.
    inputs : iterable of (str, path or None)
        The run's input files, which the output must not replace, each with what it is
        (``("the map", "floor.png")``; a path of ``None`` is skipped).
    beside : sequence of str
        Extensions of files written next to it (a ROS map's ``".pgm"``), checked
        against ``inputs`` too.
    kind : str
        What the file is (``"a picture is a PNG file"``), for the message about its extension.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        For a folder, an extension the format does not take, a missing or read-only
        folder, or one of ``inputs``.
    """
    path = Path(path)
    head = f"{what} {path}"
    if path.is_dir():
        raise OutputError(f"{head}: that is a folder; name a file in it")
    special = _is_special(path)
    if suffixes and not special and path.suffix.lower() not in suffixes:
        names = " or ".join(f"*{s}" for s in suffixes)
        raise OutputError(f"{head}: {kind or 'its format is known by its extension'}, name it {names}")
    for label, given in inputs:
        if given is None or not str(given):
            continue
        for written in (path, *(path.with_suffix(s) for s in beside)):
            if _same(written, Path(given)):
                raise OutputError(
                    f"{head}: that would overwrite {label} {quote(str(given))}; name another file"
                )
    if special:
        if not os.access(path, os.W_OK):
            raise OutputError(f"{head}: not writable")
        return path
    folder = Path(os.path.realpath(path)).parent
    if not folder.is_dir():
        raise OutputError(f"{head}: cannot write it: no such folder {quote(str(path.parent))}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{head}: cannot write it: the folder {quote(str(path.parent))} is not writable")
    return path


def prepare_folder(path: str | os.PathLike[str], what: str) -> Path:
    """The folder a command writes its files in (``dpp paper --out``, ``dpp bench --out``),
    made if missing and checked writable before any work.

    Raises
    ------
    OutputError
        If it is a file, cannot be made, or cannot be written.
    """
    path = Path(path)
    head = f"{what} {path}"
    if path.exists() and not path.is_dir():
        raise OutputError(f"{head}: that is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{head}: cannot make the folder ({_reason(exc)})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"{head}: the folder is not writable")
    return path


class CheckedFile:
    """A binary file whose every write is written whole or raises (no short write is lost).

    What the writer of a format (mcap's, Pillow's into a buffer) needs: ``write``,
    ``tell``, ``flush``.  Bytes go to the operating system at each ``write``, so what was
    written survives the process being killed.
    """

    def __init__(self, fd: int, *, special: bool = False) -> None:
        self.fd = fd
        self.closed = False
        self.special = special
        self.size = 0

    def writable(self) -> bool:
        """Always True: the file is open for writing."""
        return True

    def flush(self) -> None:
        """Nothing is buffered here: each write went to the operating system."""

    def write(self, data: Any) -> int:
        """Write all of ``data`` (any bytes-like object) and return its length.

        Raises
        ------
        OSError
            The write failed, or the device took nothing (ENOSPC).
        """
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            n = os.write(self.fd, view[done:])
            if n <= 0:  # a device that takes nothing and says nothing
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += n
        self.size += done
        return done

    def tell(self) -> int:
        """The number of bytes written so far."""
        return self.size

    def sync(self) -> None:
        """fsync the file; a device that cannot be synced (``EINVAL``) is not an error."""
        try:
            os.fsync(self.fd)
        except OSError as exc:
            if not (self.special and exc.errno in (errno.EINVAL, errno.EOPNOTSUPP)):
                raise

    def close(self) -> None:
        """Close the file descriptor; a second close does nothing."""
        if not self.closed:
            fd, self.fd, self.closed = self.fd, -1, True
            os.close(fd)


def partial_path(path: str | os.PathLike[str]) -> Path:
    """Where a recording is written until it is complete: ``run.mcap`` -> ``run.partial.mcap``."""
    path = Path(path)
    return path.with_name(path.stem + PARTIAL_INFIX + path.suffix)


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _remove_stale_temps(target: Path, suffix: str = "") -> None:
    """Remove the temporary files an earlier writer of ``target`` left when it was killed
    (``.NAME.PID.tmp``, PID no longer running): a crash must not leave litter that grows."""
    stem = target.name if not suffix else target.stem
    for old in target.parent.glob(f".{stem}.*.tmp{suffix}"):
        pid = old.name[len(stem) + 2 : len(old.name) - len(".tmp" + suffix)]
        if not pid.isdigit() or int(pid) == os.getpid() or _running(int(pid)):
            continue
        with contextlib.suppress(OSError):
            old.unlink()


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process: alive
        return True
    return True


class AtomicFile:
    """One output file being written: a temporary file beside it, renamed over it by
    :meth:`commit` when complete, removed by :meth:`abort` (or kept, for a recording).

    Parameters
    ----------
    path : path-like
        The destination.
    what : str
        The option or function that names it, for messages.
    temp : path-like, optional
        The temporary file's name (default: a hidden unique name in the same folder).
    """

    def __init__(
        self, path: str | os.PathLike[str], what: str, *, temp: str | os.PathLike[str] | None = None
    ):
        self.path = Path(path)
        self.what = what
        self.special = _is_special(self.path)
        # A link to a regular file: the file it names is replaced, the link kept.
        self.target = self.path if self.special else Path(os.path.realpath(self.path))
        try:
            if self.special:
                self.temp: Path | None = None
                fd = os.open(self.path, os.O_WRONLY | os.O_NOCTTY)
            else:
                default = self.target.with_name(f".{self.target.name}.{os.getpid()}.tmp")
                if temp is None:
                    _remove_stale_temps(self.target)
                self.temp = Path(temp) if temp is not None else default
                flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0)
                fd = os.open(self.temp, flags, 0o666)
        except OSError as exc:
            raise self.error(exc) from None
        self.file = CheckedFile(fd, special=self.special)
        self.done = False

    def error(self, exc: OSError, kept: str = "") -> OutputError:
        """The one line of a failed write (the old file is kept: it was never touched)."""
        old = "" if self.special or not self.target.exists() else f"; the old {self.path.name} is kept"
        return OutputError(f"{self.what} {self.path}: cannot write it ({_reason(exc)}){old}{kept}")

    def commit(self) -> Path:
        """Flush, fsync, check and rename the file into place."""
        try:
            self.file.flush()
            self.file.sync()
            size = self.file.size
            self.file.close()
            if self.temp is not None:
                if self.temp.stat().st_size != size:
                    raise OSError(errno.EIO, f"{self.temp.stat().st_size} bytes on disk of {size} written")
                with contextlib.suppress(OSError):  # the new file keeps the old one's permissions
                    os.chmod(self.temp, stat.S_IMODE(self.target.stat().st_mode))
                os.replace(self.temp, self.target)
                _sync_folder(self.target.parent)
        except OSError as exc:
            self.abort()
            raise self.error(exc) from None
        self.done = True
        return self.path

    def abort(self, *, keep: bool = False) -> None:
        """Close and remove the temporary file (``keep``: leave it where it is)."""
        self.file.close()
        if self.temp is not None and not keep and not self.done:
            with contextlib.suppress(OSError):
                self.temp.unlink()


@contextlib.contextmanager
def replacing(path: str | os.PathLike[str], what: str) -> Iterator[CheckedFile]:
    """Write ``path`` through a file object; it replaces the old file only if the block
    ends without an exception and every byte reached the disk.

    Raises
    ------
    OutputError
        If a write, the flush, the fsync or the rename fails (the old file is kept).
    """
    out = AtomicFile(path, what)
    try:
        yield out.file
    except OSError as exc:
        out.abort()
        raise out.error(exc) from None
    except BaseException:
        out.abort()
        raise
    out.commit()


def write_bytes(path: str | os.PathLike[str], data: bytes, what: str) -> Path:
    """Write ``data`` to ``path`` by the rule (:func:`replacing`)."""
    with replacing(path, what) as f:
        f.write(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str, what: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` by the rule (:func:`replacing`)."""
    return write_bytes(path, text.encode(encoding), what)


def write_files(files: Mapping[str | os.PathLike[str], bytes], what: str) -> list[Path]:
    """Write several files that belong together (a YAML and its image): every one is
    written and synced first, then all are renamed into place, in the order given (put
    the file that names the others last); if any write fails, none replaces its old file."""
    pending: list[AtomicFile] = []
    try:
        for path, data in files.items():
            out = AtomicFile(path, what)
            pending.append(out)
            try:
                out.file.write(data)
                out.file.flush()
                out.file.sync()
            except OSError as exc:
                raise out.error(exc) from None
    except BaseException:
        for out in pending:
            out.abort()
        raise
    return [out.commit() for out in pending]


def save_figure(fig: Any, path: str | os.PathLike[str], what: str, **savefig: Any) -> Path:
    """A matplotlib figure to ``path`` by the rule, in the format of its extension
    (``.png`` where the name has none the format knows: a device)."""
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    if _is_special(Path(path)):
        fmt = "png"
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, **savefig)
    return write_bytes(path, buffer.getvalue(), what)


@contextlib.contextmanager
def replacing_path(path: str | os.PathLike[str], what: str) -> Iterator[Path]:
    """A temporary file's path with ``path``'s extension, for a writer that must open the
    file itself (ffmpeg); it replaces ``path`` when the block ends and the file is whole."""
    path = Path(path)
    target = Path(os.path.realpath(path))
    temp = target.with_name(f".{target.stem}.{os.getpid()}.tmp{target.suffix}")
    _remove_stale_temps(target, target.suffix)
    try:
        yield temp
        fd = os.open(temp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            temp.unlink()
        old = f"; the old {path.name} is kept" if target.exists() else ""
        raise OutputError(f"{what} {path}: cannot write it ({_reason(exc)}){old}") from None
    except BaseException:
        with contextlib.suppress(OSError):
            temp.unlink()
        raise


# -- the standard output -----------------------------------------------------------
def check_stdout() -> None:
    """Refuse, before any work, to run a command whose result has nowhere to go (the
    standard output closed: ``dpp navigate ... >&-``, where Python's ``sys.stdout`` is
    None and a print would vanish)."""
    if sys.stdout is None:
        raise OutputError(
            "the standard output is closed: the result would be lost (give it a file or a pipe)"
        )


def emit(text: str) -> None:
    """Print one line of a command's result on the standard output; a failed write raises
    :class:`OutputError` (see :func:`finish_stdout`)."""
    stream = sys.stdout
    if stream is None:
        check_stdout()
        return
    try:
        stream.write(text + "\n")
    except (OSError, ValueError) as exc:
        _silence_stdout(stream)
        reason = _reason(exc) if isinstance(exc, OSError) else str(exc)
        raise OutputError(f"cannot write the result to the standard output ({reason})") from None


def finish_stdout() -> None:
    """Flush the standard output; a result that could not be written (a full disk, a
    closed pipe) raises :class:`OutputError`, and the stream is pointed at ``os.devnull``
    so that Python's own flush at exit does not fail again with a traceback."""
    stream = sys.stdout
    if stream is None:
        return
    try:
        stream.flush()
    except (OSError, ValueError) as exc:
        _silence_stdout(stream)
        reason = _reason(exc) if isinstance(exc, OSError) else str(exc)
        raise OutputError(f"cannot write the result to the standard output ({reason})") from None


def _silence_stdout(stream: Any) -> None:
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        os.close(devnull)


def guarded(write: Callable[[], Any], failures: list[str]) -> None:
    """Run ``write()`` (a side output's); an :class:`OutputError` is added to ``failures``
    instead of ending the command, so the run's result is still printed."""
    try:
        write()
    except OutputError as exc:
        failures.append(str(exc))


__all__ = [
    "PARTIAL_INFIX",
    "AtomicFile",
    "CheckedFile",
    "CutOffWarning",
    "OutputError",
    "check_destination",
    "check_stdout",
    "emit",
    "finish_stdout",
    "guarded",
    "partial_path",
    "prepare_folder",
    "replacing",
    "replacing_path",
    "save_figure",
    "write_bytes",
    "write_files",
    "write_text",
]
