"""Writing outputs without destroying anything: check the path first, write beside it, rename.

Every writer of the project (MCAP logs, JSON, npz, figures) goes through `atomic_write`:
the data goes to a temporary file in the target's folder, which is renamed over the target only
once complete, so a full disk, an error or Ctrl-C (``KeyboardInterrupt``) leaves the earlier
file as it was and no temporary behind; a write that fails (``No space left on device``, a
file-size limit) raises an ``OutputError`` naming the output. `check_output` is called
before any computation: it refuses an empty path, a missing or unwritable folder, an output that
is one of the inputs, and one that is not a regular file (a device such as ``/dev/full`` or
``/dev/null``, a FIFO, a socket, a folder): the rename would replace it by a file, which as
root destroys a device node. `atomic_write` refuses such a target too.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import stat
import tempfile
from collections.abc import Iterable, Iterator

from ._errors import OutputError

PathLike = str | os.PathLike


def _same(a: pathlib.Path, b: pathlib.Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


_KINDS = ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"))


def _special(p: pathlib.Path) -> str | None:
    """What ``p`` is when it exists and is neither a regular file nor a folder
    (``"a character device"``); None otherwise."""
    try:
        mode = os.stat(p).st_mode
    except OSError:  # missing (or unreadable: the write itself will say so)
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def _refuse_special(p: pathlib.Path, what: str) -> None:
    kind = _special(p)
    if kind is not None:
        raise OutputError(p, f"{what} is {kind}, not a regular file: refused (it would be replaced "
                          "by a file); give a file path")


def check_output(path: PathLike, inputs: Iterable[PathLike] = (), *, what: str = "output",
                 directory: bool = False) -> pathlib.Path:
    """Check that ``path`` can be written without destroying an input; return it as a Path.

    Args:
        path: the output file (or folder, with ``directory=True``).
        inputs: paths the same run reads; the output may be none of them.
        what: how the message names the output (``"--json"``).
        directory: ``path`` is a folder that will be created if missing.

    Raises:
        OutputError: the path is empty, its folder does not exist or is not writable, it is a
            folder where a file is wanted (or the reverse), it exists and is not a regular
            file or folder (a device, a FIFO, a socket), or it is one of ``inputs``.
    """
    if path is None or str(path).strip() == "":
        raise OutputError("" if path is None else str(path), f"{what}: an empty path names no file")
    p = pathlib.Path(path).expanduser()
    for i in inputs:
        q = pathlib.Path(i).expanduser()
        if _same(p, q) or p.resolve() == q.resolve():
            raise OutputError(p, f"{what} is also an input: writing it would destroy the input")
    _refuse_special(p, what)
    if directory:
        if p.exists() and not p.is_dir():
            raise OutputError(p, f"{what} exists and is not a folder")
        parent = p if p.exists() else p.parent
    else:
        if p.is_dir():
            raise OutputError(p, f"{what} is a folder, not a file")
        parent = p.parent
    parent = parent if str(parent) else pathlib.Path(".")
    if not parent.is_dir():
        raise OutputError(p, f"folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(p, f"folder {str(parent)!r} is not writable")
    if p.exists() and not p.is_dir() and not os.access(p, os.W_OK):
        raise OutputError(p, f"{what} exists and is not writable")
    return p


@contextlib.contextmanager
def atomic_write(path: PathLike, mode: str = "wb") -> Iterator:
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    On any exception (``KeyboardInterrupt`` included) the temporary file is removed and
    ``path`` is left as it was. The data are flushed and fsynced before the rename. A target
    that exists and is not a regular file (a device, a FIFO, a socket, a folder) is refused
    before anything is written.

    Args:
        path: the target file.
        mode: ``"wb"`` or ``"w"`` (text, UTF-8).

    Yields:
        The open temporary file.

    Raises:
        OutputError: the target is not a regular file, or the write failed (a full disk, a
            file-size limit, a folder that cannot be written: the message names ``path`` and
            the reason); nothing is left half-written.
    """
    p = pathlib.Path(path)
    _refuse_special(p, "the output")
    if p.is_dir():
        raise OutputError(p, "the output is a folder, not a file")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=p.parent if str(p.parent) else ".")
    except OSError as e:
        raise _failed(p, e) from e
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; give the file the usual mode
        _refuse_special(p, "the output")  # made one while this was written
        os.replace(tmp, p)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            raise _failed(p, e) from e
        raise


def _failed(p: pathlib.Path, e: OSError) -> OutputError:
    """The error of a write to ``p`` that failed with ``e`` (``No space left on device``)."""
    return OutputError(p, f"cannot be written ({e.strerror or e}); nothing was written there (an "
                       "earlier file is left as it was)")


def write_bytes(path: PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see `atomic_write`)."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def write_text(path: PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see `atomic_write`)."""
    with atomic_write(path, "w") as fh:
        fh.write(text)
