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
import errno
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

#: a temporary file's name is at most this long (most file systems' NAME_MAX), whatever the target's length
_NAME_MAX = 255


@dataclass
class _Staged:
    tmp: str  # the temporary file holding the target's new content
    edits: tuple | None = None  # the identity of the file this write edits in place, as the command read it
    name: str = ""  # the target as the command named it (for messages)


@dataclass
class _Session:
    inputs: dict = field(default_factory=dict)  # (st_dev, st_ino) of every file read -> its identity then
    staged: dict = field(default_factory=dict)  # target path -> _Staged
    warnings: list = field(default_factory=list)  # warnings.WarningMessage records (the CLI's catch_warnings list)
    force: bool = False  # --force: a write-protected target may be replaced
    held: list = field(default_factory=list)  # descriptors of the text inputs, open until the session ends
    read_as: dict = field(default_factory=dict)  # absolute path of each file read -> its identity then
    created_folders: list = field(default_factory=list)  # folders made for outputs: removed on failure if empty
    temporaries: set = field(default_factory=set)  # temporary files made and not yet renamed: deleted on failure


_SESSION: contextvars.ContextVar[_Session | None] = contextvars.ContextVar("ptzcal_output_session", default=None)
_LIVE: list[_Session] = []  # the sessions open now, in any thread (for discard_live_sessions)


def discard_live_sessions() -> None:
    """Delete the staged files of every open session (the CLI's signal watchdog, from another thread, when the
    main thread could not unwind)."""
    for session in list(_LIVE):
        for tmp in [s.tmp for s in list(session.staged.values())] + list(session.temporaries):
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _stat(path) -> os.stat_result | None:
    try:
        return os.stat(path)
    except (OSError, ValueError):
        return None


def _file_id(path) -> tuple[int, int] | None:
    st = _stat(path)
    return None if st is None else (st.st_dev, st.st_ino)


def _identity(st: os.stat_result) -> tuple[int, int, int, int]:
    """What tells one version of a file from another: device, inode, size, modification time (ns)."""
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def register_input(path, *, hold: bool = False) -> None:
    """Record that the running command read ``path`` (``-``: standard input, when that is a file), so that
    no output overwrites it and an edit in place can tell whether it changed since (no-op outside a session).

    ``hold``: keep the file open until the command ends (text inputs: a model file edited in place), so that
    its inode cannot be reused by another program's new file and the identity compared at the end is sound.
    """
    session = _SESSION.get()
    if session is None:
        return
    try:
        if str(path) == "-":
            st = os.fstat(sys.stdin.fileno())
        elif hold:
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO does not block the open
            session.held.append(fd)
            st = os.fstat(fd)
        else:
            st = os.stat(path)
    except (AttributeError, OSError, ValueError):  # closed, missing, not a real file: the reader reports it
        return
    if st is not None:
        session.inputs.setdefault((st.st_dev, st.st_ino), _identity(st))
        if str(path) != "-":
            session.read_as.setdefault(os.path.abspath(path), _identity(st))


def set_force(force: bool) -> None:
    """``--force``: the running command may replace write-protected files (as ``cp -f``)."""
    session = _SESSION.get()
    if session is not None:
        session.force = bool(force)


@contextlib.contextmanager
def output_session():
    """Stage every write until the block succeeds; then rename all staged files onto their targets.

    On an exception (including KeyboardInterrupt / SystemExit) every staged temporary file is deleted,
    and no target is touched.
    """
    session = _Session()
    token = _SESSION.set(session)
    _LIVE.append(session)
    try:
        try:
            yield session
        except BaseException:
            _SESSION.reset(token)
            _discard(session)
            for folder in reversed(session.created_folders):  # only if still empty: rmdir refuses otherwise
                with contextlib.suppress(OSError):
                    os.rmdir(folder)
            raise
        _SESSION.reset(token)
        try:
            _commit_all(session)
        finally:
            _discard(session)
    finally:
        _LIVE.remove(session)


def _discard(session: _Session) -> None:
    for tmp in [s.tmp for s in session.staged.values()] + list(session.temporaries):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    session.staged.clear()
    session.temporaries.clear()
    for fd in session.held:
        with contextlib.suppress(OSError):
            os.close(fd)
    session.held.clear()


def _commit_all(session: _Session) -> None:
    """Rename every staged file onto its target, after checking all of them: none is an input of the command
    (a file read after the output was staged), none of the files edited in place changed meanwhile."""
    for target, staged in session.staged.items():
        _check_not_input(Path(target), session, staged.edits[:2] if staged.edits is not None else None,
                         staged.name)
        if staged.edits is not None:
            _check_unchanged(Path(target), staged.edits, staged.name)
    while session.staged:
        target, staged = next(iter(session.staged.items()))
        _commit(staged, Path(target))
        del session.staged[target]


def commit_staged() -> None:
    """Rename the files staged so far onto their targets now (for a command whose output is complete
    although it will exit 1, e.g. ``center`` with targets out of the head's range)."""
    session = _SESSION.get()
    if session is not None:
        _commit_all(session)


def session_warnings() -> list[str]:
    """The PtzcalWarning messages recorded so far in the running command (each once), for the output's
    ``warnings`` list; empty outside a session."""
    from ..errors import PtzcalWarning

    session = _SESSION.get()
    if session is None:
        return []
    return list(dict.fromkeys(str(w.message) for w in session.warnings if issubclass(w.category, PtzcalWarning)))


def check_writable(path, *, edits=None, inputs: bool = True) -> None:
    """InputError when ``path`` cannot be an output: its folder is missing, it is a folder, its name is too
    long for the file system, it is write-protected (unless ``--force``), or (inside an output session, when
    ``inputs``) it is a file the command has read, other than ``edits`` (the one file the command edits in
    place)."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {target}: folder {folder} does not exist")
    _check_name_length(target, folder)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:  # a name too long, a loop of links, a file where a folder should be
        raise InputError(f"cannot write {target}: {exc.strerror}") from None
    if st is not None and target.is_dir():
        raise InputError(f"cannot write {target}: it is a folder")
    session = _SESSION.get()
    if st is not None and target.is_file() and _write_protected(target, st) and not (session and session.force):
        raise InputError(f"cannot write {target}: it is write-protected (mode {st.st_mode & 0o777:04o}); "
                         "--force replaces it")
    if session is not None and inputs:
        _check_not_input(target, session, _file_id(edits) if edits is not None else None)


def _write_protected(target: Path, st: os.stat_result) -> bool:
    """No write permission for this user, or no write bit at all (what ``cp`` and ``rm`` call write-protected,
    also for root, whom permissions do not stop)."""
    return not os.access(target, os.W_OK) or not st.st_mode & 0o222


def _check_name_length(target: Path, folder: Path) -> None:
    try:
        limit = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = _NAME_MAX
    if len(os.fsencode(target.name)) > limit:
        raise InputError(f"cannot write {target}: the name is {len(os.fsencode(target.name))} bytes, longer than "
                         f"the file system's limit of {limit}")


def _check_not_input(target: Path, session: _Session, edits_id: tuple[int, int] | None, name: str = "") -> None:
    """InputError when ``target`` is a file the command read, other than the one it edits (``edits_id``:
    its device and inode)."""
    fid = _file_id(target)
    if fid is not None and fid in session.inputs and fid != edits_id:
        raise InputError(f"refusing to overwrite {name or target}: it is an input of this command "
                         "(write the output to another file)")


def _check_unchanged(target: Path, as_read: tuple, name: str = "") -> None:
    st = _stat(target)
    if st is None or _identity(st) != as_read:
        raise InputError(f"{name or target} was changed by another program while this command ran; nothing written "
                         "(run the command again to apply it to the new content)")


def make_output_folder(path) -> None:
    """Create the folder ``path`` for output files (``--draw DIR``) unless it exists. Its parent must exist (as
    for ``-o``); a file of that name is an InputError. Inside an :func:`output_session` a folder made here is
    removed again when the command fails (if nothing else was put in it)."""
    folder = Path(path)
    if folder.is_dir():
        return
    parent = folder.parent if str(folder.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot create folder {folder}: folder {parent} does not exist")
    try:
        folder.mkdir()
    except OSError as exc:
        raise InputError(f"cannot create folder {folder}: {exc.strerror}") from None
    session = _SESSION.get()
    if session is not None:
        session.created_folders.append(str(folder))


def _commit(staged: _Staged, target: Path) -> None:
    try:
        mode = target.stat().st_mode & 0o7777
    except OSError:
        mode = 0o666 & ~_umask()
    try:
        os.chmod(staged.tmp, mode)
        if staged.edits is None:
            os.replace(staged.tmp, target)
            return
        with _locked(target):  # compare and swap: no other edit lands between the check and the rename
            _check_unchanged(target, staged.edits, staged.name)
            os.replace(staged.tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(staged.tmp)
        raise InputError(f"cannot write {target}: {exc.strerror}") from None


@contextlib.contextmanager
def _locked(target: Path):
    """An exclusive ``flock`` on the file now at ``target`` (the version about to be replaced)."""
    import fcntl

    fd = os.open(target, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _temporary(target: Path, folder: Path) -> str:
    """A new empty file next to ``target`` named ``.<target name>.<random><suffix>``, the name shortened so
    that it fits the file system's name limit whenever the target's own name does."""
    suffix = target.suffix if len(target.suffix) <= 16 else ".tmp"
    room = _NAME_MAX - len(suffix) - 2 - 8 - 8  # the dots, mkstemp's 8 random characters, some margin
    stem = os.fsdecode(os.fsencode(target.name)[:room]) if len(os.fsencode(target.name)) > room else target.name
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=suffix, dir=folder)
    except UnicodeDecodeError:  # the cut fell inside a multi-byte character
        fd, tmp = tempfile.mkstemp(prefix=".ptzcal.", suffix=suffix, dir=folder)
    session = _SESSION.get()
    if session is not None:  # at once: a signal before the caller's try block must not leave it behind
        session.temporaries.add(tmp)
    os.close(fd)
    return tmp


def _write_error(target, exc: OSError) -> InputError:
    """The one-line error of a write that failed: the disk is full, the file size limit (``ulimit -f``)..."""
    reason = exc.strerror or str(exc)
    if exc.errno == errno.EFBIG:
        reason += " (the file size limit, ulimit -f?)"
    return InputError(f"cannot write {target}: {reason}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, edits=None):
    """Yield a temporary path next to ``path``; on success rename it to ``path``, on error delete it.

    The new file gets the permissions of the file it replaces, else those of a newly created file
    (0666 less the umask), not the private 0600 of a temporary file. An unwritable folder or target
    is an InputError naming the file (:func:`check_writable`); so is a write that fails (a full disk,
    the file size limit). Inside an :func:`output_session` the rename waits until the session ends, and
    two outputs of one command with the same name are refused. A symbolic link is followed (the file it
    names is replaced, the link stays); a device or pipe (``/dev/null``, ``/dev/stdout``, a FIFO) is
    written directly, never replaced by a regular file. ``edits``: the input file this write edits in
    place: the new content replaces it only if no other program replaced or changed it since it was read
    (checked under an ``flock``), else InputError.
    """
    target = Path(path)
    check_writable(target, edits=edits)
    if target.is_symlink():
        target = Path(os.path.realpath(target))
    session = _SESSION.get()
    key = os.path.abspath(target)
    if session is not None and key in session.staged:
        raise InputError(f"two outputs of this command are named {path}: give each its own file name")
    if target.exists() and not target.is_file():  # a device or a pipe: no rename onto it
        try:
            yield str(target)
        except OSError as exc:
            raise _write_error(target, exc) from None
        return
    folder = target.parent if str(target.parent) else Path(".")
    try:
        tmp = _temporary(target, folder)
    except OSError as exc:
        raise InputError(f"cannot write {target}: {exc.strerror}") from None
    try:
        yield tmp
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _write_error(target, exc) from None
        raise
    staged = _Staged(tmp, _edit_identity(session, target, edits), os.fspath(path))
    if session is None:
        _commit(staged, target)
        return
    session.staged[key] = staged


def _edit_identity(session: _Session | None, target: Path, edits) -> tuple | None:
    """The identity of the file ``edits`` as the command read it, when this write replaces it (edits it in
    place); its identity now when no reader recorded it."""
    if edits is None or session is None:
        return None
    st, edited = _stat(target), _stat(edits)
    as_read = session.read_as.get(os.path.abspath(edits))
    if st is None or edited is None:
        return as_read if os.path.abspath(edits) == os.path.abspath(target) else None
    if (st.st_dev, st.st_ino) != (edited.st_dev, edited.st_ino):
        return None
    return as_read or _identity(st)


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
