"""Files in and out, in one place: inputs read only from regular files (never blocking on a pipe or a
device); outputs checked before any work, written atomically, never a special file clobbered.

An input file (a YAML file, a CSV) is read by :func:`read_regular`: it must be a regular file (or a
symlink to one). A named pipe, a socket or a device is refused without waiting for it, so a FIFO with
no writer, or ``/dev/zero``, cannot make a command hang.

A command calls :func:`check_destination` for each output *before* it does its work (so a bad path
costs nothing and is reported with exit code 2), and hands the returned :class:`Destination` to
:func:`write_text` or :func:`write_bytes` at the end.  The rules:

* ``-`` is standard output, where the command allows it (``stdout_ok``).
* A regular file (or a symlink to one) is replaced atomically: the data goes to a temporary file in
  the same folder, then ``os.replace``.  A replaced file keeps its mode; a new file gets
  ``0o666 & ~umask``, like any file a shell redirection creates.
* Without ``force`` an existing file is refused, and the file is published with ``os.link``, which
  fails if the name appeared meanwhile: two runs with the same ``--out`` cannot both succeed.
* A character device or a FIFO (``/dev/null``, ``/dev/stdout``, a named pipe) is written through,
  never replaced by a regular file; anything else that is not a regular file (a directory, a block
  device, a socket) is refused.
* Inputs of the command (``protect``) are never overwritten, whatever ``force`` says.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

STDOUT = "-"
_THROUGH = ("/dev/stdout", "/dev/stderr", "/dev/fd/", "/proc/self/fd/")


@dataclass(frozen=True)
class Destination:
    """Where an output goes, as checked by :func:`check_destination`."""

    shown: str  # as the user wrote it, for messages
    option: str  # e.g. "--out"
    target: Path | None  # the file to write (symlinks resolved); None: standard output
    how: str  # "stdout", "new" (must not exist), "replace" (a regular file may be replaced), "stream"
    mode: int | None = None  # the mode an existing regular file keeps
    owner: tuple[int, int] | None = None  # and its owner and group (kept when we may, e.g. as root)


def _folder(p: Path) -> Path:
    return p.parent if str(p.parent) else Path(".")


def _err(option: str, shown: str, what: str) -> InputError:
    return InputError(f"{option} {shown}: {what}")


def check_destination(
    path: str | Path | None,
    option: str = "--out",
    *,
    force: bool = True,
    protect: Iterable[Path | None] = (),
    stdout_ok: bool = False,
    force_hint: bool = True,
) -> Destination | None:
    """Check an output path before the work; ``None`` in, ``None`` out (no output asked for).

    ``force``: an existing regular file may be replaced (commands without a ``--force`` flag pass True);
    ``force_hint``: the message for an existing file suggests ``--force``.
    """
    if path is None:
        return None
    try:
        return _check(path, option, force, protect, stdout_ok, force_hint)
    except OSError as e:  # e.g. a name too long for the file system, a loop of symbolic links
        raise _err(option, str(path), f"cannot use: {e.strerror or e}") from None


def _check(
    path: str | Path, option: str, force: bool, protect: Iterable[Path | None], stdout_ok: bool, force_hint: bool
) -> Destination:
    shown = str(path)
    if shown == STDOUT:
        if not stdout_ok:
            raise _err(option, shown, "this output cannot go to standard output; give a file name")
        return Destination(shown, option, None, "stdout")
    p = Path(path)
    target = p
    if shown.startswith(_THROUGH):  # /dev/stdout and friends: the file descriptor, whatever it is
        if not os.path.exists(p):
            raise _err(option, shown, "does not exist")
        return Destination(shown, option, p, "stream")
    if p.is_symlink():
        target = Path(os.path.realpath(p))
        if not os.path.lexists(target):
            raise _err(option, shown, f"is a symbolic link to {target}, which does not exist")
    for q in protect:
        if q is not None and q.exists() and target.exists() and os.path.samefile(target, q):
            raise _err(option, shown, "refusing to overwrite an input file; choose another output path")
    folder = _folder(target)
    if not folder.is_dir():
        raise _err(option, shown, f"folder {_folder(p)} does not exist")
    try:
        st = target.stat()
    except FileNotFoundError:
        st = None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise _err(option, shown, "is a directory; give a file name")
        if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
            if not os.access(target, os.W_OK):
                raise _err(option, shown, "not writable")
            return Destination(shown, option, target, "stream")
        if not stat.S_ISREG(st.st_mode):
            raise _err(option, shown, "is not a regular file, a character device or a FIFO; refusing to replace it")
        if not force:
            raise _err(option, shown, "exists; use --force to overwrite" if force_hint else "exists")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise _err(option, shown, f"folder {folder} is not writable")
    if st is None:
        return Destination(shown, option, target, "replace" if force else "new")
    return Destination(shown, option, target, "replace", stat.S_IMODE(st.st_mode), (st.st_uid, st.st_gid))


def check_destinations_in(
    folder: Path, names: Iterable[str], option: str = "--out", *, protect: Iterable[Path | None] = ()
) -> dict[str, Destination]:
    """:func:`check_destination` (``force``) for every file ``names`` of an output folder, before the work.

    A folder that does not exist yet (the command makes it just before writing) has no files in the
    way: its parent must be a writable folder.
    """
    names = list(names)
    if os.path.lexists(folder) or folder.is_dir():
        protect = list(protect)
        out = {n: check_destination(folder / n, option, force=True, protect=protect) for n in names}
        return {n: d for n, d in out.items() if d is not None}
    parent = _folder(folder)
    if not parent.is_dir():
        raise _err(option, str(folder), f"folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _err(option, str(folder), f"folder {parent} is not writable")
    return {n: Destination(str(folder / n), option, folder / n, "replace") for n in names}


def write_text(dest: Destination | None, text: str | Iterable[str]) -> None:
    """Write text (UTF-8), or an iterable of text chunks (streamed: the whole text is never held)."""
    if isinstance(text, str):
        write_bytes(dest, text.encode("utf-8"))
    else:
        write_bytes(dest, (chunk.encode("utf-8") for chunk in text))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_all(items: Iterable[tuple[Destination | None, bytes]]) -> None:
    """Several outputs of one command, all or none: nothing takes its name before every one is ready.

    The streams (a FIFO, a device) are opened first, so a named pipe with no reader fails before any
    file is written; the files are then written to temporaries beside them, and only when all of them
    are complete does each take its name; the streams and standard output are written last.
    """
    todo = [(d, bytes(data)) for d, data in items if d is not None]
    streams: list[tuple[Destination, int, bytes]] = []
    staged: list[tuple[Destination, str]] = []
    ready = False
    cur: Destination | None = None
    try:
        for cur, data in todo:
            if cur.how == "stream":
                streams.append((cur, _open_stream(cur), data))
        for cur, data in todo:
            if cur.how in ("new", "replace"):
                staged.append((cur, _stage(cur, (data,))))
        for cur, tmp in staged:
            _publish(cur, tmp)
        ready = True
    except OSError as e:
        assert cur is not None
        raise _err(cur.option, cur.shown, f"cannot write: {e.strerror or e}") from None
    finally:
        for _, tmp in staged:
            if os.path.lexists(tmp):
                os.unlink(tmp)
        if not ready:  # the streams are closed unwritten
            for _, fd, _ in streams:
                os.close(fd)
    for i, (d, fd, data) in enumerate(streams):
        try:
            _stream_to(fd, (data,))
        except OSError as e:
            for _, other, _ in streams[i + 1 :]:
                os.close(other)
            raise _err(d.option, d.shown, f"cannot write: {e.strerror or e}") from None
    for d, data in todo:
        if d.how == "stdout":
            write_bytes(d, data)


def write_bytes(dest: Destination | None, data: bytes | Iterable[bytes]) -> None:
    """Write to a checked destination; any failure leaves no file and no temporary file behind."""
    if dest is None:
        return
    chunks: Iterable[bytes] = (data,) if isinstance(data, bytes | bytearray) else data
    try:
        if dest.how == "stdout":
            sys.stdout.flush()
            out = sys.stdout.buffer if hasattr(sys.stdout, "buffer") else None
            for chunk in chunks:
                if out is not None:
                    out.write(chunk)
                else:
                    sys.stdout.write(chunk.decode("utf-8"))
            sys.stdout.flush()
            return
        assert dest.target is not None
        if dest.how == "stream":
            _write_stream(dest, chunks)
        else:
            _write_atomic(dest, chunks)
    except OSError as e:
        raise _err(dest.option, dest.shown, f"cannot write: {e.strerror or e}") from None


def _write_stream(dest: Destination, chunks: Iterable[bytes]) -> None:
    _stream_to(_open_stream(dest), chunks)


def _open_stream(dest: Destination) -> int:
    assert dest.target is not None
    flags = os.O_WRONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
    if dest.target.is_file():  # /dev/stdout redirected to a file: the shell truncated it (>) or not (>>)
        flags |= os.O_APPEND
    try:
        return os.open(dest.target, flags)  # no O_CREAT, no O_TRUNC: a device or a pipe, never a new file
    except OSError as e:
        if e.errno == errno.ENXIO:  # a FIFO without a reader: fail instead of waiting for ever
            raise _err(dest.option, dest.shown, "is a named pipe with no reader") from None
        raise


def _stream_to(fd: int, chunks: Iterable[bytes]) -> None:
    """Write to an open stream, then close it."""
    try:
        os.set_blocking(fd, True)
        for chunk in chunks:
            view = memoryview(chunk)
            while view:
                n = os.write(fd, view)
                view = view[n:]
    finally:
        os.close(fd)


def _write_atomic(dest: Destination, chunks: Iterable[bytes]) -> None:
    tmp = _stage(dest, chunks)
    try:
        _publish(dest, tmp)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)


def _stage(dest: Destination, chunks: Iterable[bytes]) -> str:
    """The data in a temporary file beside the target (its mode and owner set); the temporary's path."""
    target = dest.target
    assert target is not None
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=_folder(target))
    try:
        with os.fdopen(fd, "wb") as fh:
            for chunk in chunks:
                fh.write(chunk)
            fh.flush()
            os.fchmod(fh.fileno(), dest.mode if dest.mode is not None else 0o666 & ~_umask())
            if dest.owner is not None and dest.owner != (os.geteuid(), os.getegid()):
                with contextlib.suppress(PermissionError):  # only root may give a file away
                    os.fchown(fh.fileno(), *dest.owner)
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


def _publish(dest: Destination, tmp: str) -> None:
    """The staged temporary takes the target's name (``os.replace``, or exclusively for a new file)."""
    assert dest.target is not None
    if dest.how == "new":
        _publish_exclusively(dest, tmp)
    else:
        os.replace(tmp, dest.target)


def _publish_exclusively(dest: Destination, tmp: str) -> None:
    """Give the finished file its name only if that name is still free (``link`` fails if it exists)."""
    target = dest.target
    assert target is not None
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise _err(dest.option, dest.shown, "was created by someone else meanwhile; use --force to overwrite") from None
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV):
            raise
        # a file system without hard links: exclusive create, then copy (not atomic, still exclusive)
        try:
            fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            raise _err(
                dest.option, dest.shown, "was created by someone else meanwhile; use --force to overwrite"
            ) from None
        with os.fdopen(fd, "wb") as out, open(tmp, "rb") as src:
            out.write(src.read())
            os.fchmod(out.fileno(), os.stat(tmp).st_mode & 0o7777)


# ----------------------------------------------------------------------------- inputs
class NotRegularFile(Exception):
    """An input path that is not a regular file; ``what`` says what it is ("a named pipe (FIFO)", ...)."""

    def __init__(self, what: str):
        super().__init__(what)
        self.what = what


def file_kind(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, for messages ("a directory", "a named pipe (FIFO)", ...)."""
    for test, what in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a named pipe (FIFO)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return what
    return "a regular file" if stat.S_ISREG(mode) else "a special file"


def read_regular(path: str | Path, limit: int) -> bytes:
    """At most ``limit + 1`` bytes of the regular file ``path`` (more than ``limit``: the caller's "too large").

    Raises :class:`NotRegularFile` for anything else, before reading and without blocking: the file is
    checked with ``stat``, then opened with ``O_NONBLOCK`` (opening a FIFO would wait for a writer) and
    checked again on the open descriptor (the name cannot be swapped in between). ``OSError`` passes
    through (no such file, no permission).
    """
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise NotRegularFile(file_kind(st.st_mode))
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    with os.fdopen(fd, "rb") as fh:  # closes fd, whatever happens
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise NotRegularFile(file_kind(st.st_mode))
        os.set_blocking(fd, True)
        return fh.read(limit + 1)


# ----------------------------------------------------------------------------- one-call wrappers
def atomic_write_text(
    path: str | Path, text: str, protect: tuple[Path, ...] = (), force: bool = False, force_hint: bool = False
) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), protect, force, force_hint)


def atomic_write_bytes(
    path: str | Path, data: bytes, protect: tuple[Path, ...] = (), force: bool = False, force_hint: bool = False
) -> Path:
    """Check and write in one call (an existing regular file is replaced; inputs never are).

    ``force`` is kept for callers that checked the destination themselves: inputs stay protected.
    """
    dest = check_destination(path, "--out", force=True, protect=protect, force_hint=force_hint)
    write_bytes(dest, data)
    return Path(path)
