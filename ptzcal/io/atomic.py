"""Atomic output: write to a temporary file in the target's folder, then rename over the target.

A failure part-way (an exception, a full disk) never leaves a half-written or stale new file.

Inside an :func:`output_session` (the CLI opens one around every command) two more rules hold:

- every file written is staged (written to its temporary file) and renamed onto its target only when
  the whole command succeeds, so a command that fails after writing a picture leaves no file at all;
- a file the command has read (:func:`register_input`, called by the readers) is never overwritten,
  unless the writer says it edits that very file in place (``edits=path``: ``model add-zoom`` and friends).

>>> import tempfile, os
>>> d = tempfile.mkdtemp()
>>> write_text(os.path.join(d, "out.yaml"), "a: 1\\n")
>>> open(os.path.join(d, "out.yaml")).read()
'a: 1\\n'
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError


@dataclass
class _Session:
    inputs: set = field(default_factory=set)  # (st_dev, st_ino) of every file read
    staged: dict = field(default_factory=dict)  # target path -> temporary file holding its new content
    warnings: list = field(default_factory=list)  # warnings.WarningMessage records (the CLI's catch_warnings list)


_SESSION: contextvars.ContextVar[_Session | None] = contextvars.ContextVar("ptzcal_output_session", default=None)


def _file_id(path) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def register_input(path) -> None:
    """Record that the running command read ``path``, so that no output overwrites it (no-op outside a session)."""
    session = _SESSION.get()
    if session is not None and str(path) != "-":
        fid = _file_id(path)
        if fid is not None:
            session.inputs.add(fid)


@contextlib.contextmanager
def output_session():
    """Stage every write until the block succeeds; then rename all staged files onto their targets.

    On an exception (including KeyboardInterrupt / SystemExit) every staged temporary file is deleted,
    and no target is touched.
    """
    session = _Session()
    token = _SESSION.set(session)
    try:
        yield session
    except BaseException:
        _SESSION.reset(token)
        for tmp in session.staged.values():
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise
    _SESSION.reset(token)
    pending = list(session.staged.items())
    try:
        while pending:
            target, tmp = pending[0]
            _commit(tmp, Path(target))
            pending.pop(0)
    finally:
        for _, tmp in pending:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def commit_staged() -> None:
    """Rename the files staged so far onto their targets now (for a command whose output is complete
    although it will exit 1, e.g. ``center`` with targets out of the head's range)."""
    session = _SESSION.get()
    if session is None:
        return
    while session.staged:
        target, tmp = next(iter(session.staged.items()))
        del session.staged[target]
        _commit(tmp, Path(target))


def session_warnings() -> list[str]:
    """The PtzcalWarning messages recorded so far in the running command (each once), for the output's
    ``warnings`` list; empty outside a session."""
    from ..errors import PtzcalWarning

    session = _SESSION.get()
    if session is None:
        return []
    return list(dict.fromkeys(str(w.message) for w in session.warnings if issubclass(w.category, PtzcalWarning)))


def check_writable(path, *, edits=None, inputs: bool = True) -> None:
    """InputError when ``path`` cannot be an output: its folder is missing, it is a folder, or (inside an
    output session, when ``inputs``) it is a file the command has read, other than ``edits`` (the one file
    the command edits in place)."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {target}: folder {folder} does not exist")
    if target.is_dir():
        raise InputError(f"cannot write {target}: it is a folder")
    session = _SESSION.get()
    if session is not None and inputs:
        fid = _file_id(target)
        if fid is not None and fid in session.inputs and (edits is None or _file_id(edits) != fid):
            raise InputError(f"refusing to overwrite {target}: it is an input of this command "
                             "(write the output to another file)")


def _commit(tmp: str, target: Path) -> None:
    try:
        mode = target.stat().st_mode & 0o7777
    except OSError:
        mode = 0o666 & ~_umask()
    try:
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise InputError(f"cannot write {target}: {exc.strerror}") from None


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, edits=None):
    """Yield a temporary path next to ``path``; on success rename it to ``path``, on error delete it.

    The new file gets the permissions of the file it replaces, else those of a newly created file
    (0666 less the umask), not the private 0600 of a temporary file. An unwritable folder or target
    is an InputError naming the file (:func:`check_writable`). Inside an :func:`output_session` the
    rename waits until the session ends. A symbolic link is followed (the file it names is replaced,
    the link stays); a device or pipe (``/dev/null``, ``/dev/stdout``, a FIFO) is written directly,
    never replaced by a regular file.
    """
    target = Path(path)
    check_writable(target, edits=edits)
    if target.is_symlink():
        target = Path(os.path.realpath(target))
    if target.exists() and not target.is_file():  # a device or a pipe: no rename onto it
        yield str(target)
        return
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix or ".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    session = _SESSION.get()
    try:
        yield tmp
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    if session is None:
        _commit(tmp, target)
        return
    key = os.path.abspath(target)
    previous = session.staged.pop(key, None)  # written twice in one command: the last content wins
    if previous is not None:
        with contextlib.suppress(OSError):
            os.unlink(previous)
    session.staged[key] = tmp


def _umask() -> int:
    mask = os.umask(0)  # the only portable way to read it
    os.umask(mask)
    return mask


def write_bytes(path: str | os.PathLike, data: bytes, *, edits=None) -> None:
    """Write ``data`` to ``path`` atomically (``edits``: the input file this write may replace, edited in place)."""
    with atomic_path(path, edits=edits) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def write_text(path: str | os.PathLike, text: str, *, edits=None) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (``edits``: the input file this write may replace)."""
    write_bytes(path, text.encode("utf-8"), edits=edits)


def write_png(path: str | os.PathLike, image) -> None:
    """Encode ``image`` (uint8 BGR or gray array) as PNG with OpenCV and write it atomically."""
    import cv2

    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise InputError(f"cannot encode PNG for {path}")
    write_bytes(path, buf.tobytes())
