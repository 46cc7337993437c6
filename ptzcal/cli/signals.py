"""^C (SIGINT) and SIGTERM for the ``ptzcal`` command: installed first, before anything slow is imported.

What a signal does depends on how far the command got, so that its message is always true:

- ``starting`` (imports, option parsing): nothing can have been written; the process says so and ends at once
  (no traceback from an import interrupted half-way);
- ``running`` (inside the command's output session): :class:`Interrupted` unwinds the command, its staged
  outputs are deleted, and the CLI says "no output file written";
- ``done`` (the outputs are in place): the process says that they were written, and ends.

The file size limit (SIGXFSZ, ``ulimit -f``) is ignored so that the write that hits it fails with EFBIG and
becomes the one error line, instead of killing the process with a core dump. Only this module's own imports
(``os``, ``signal``, ``sys``, ``threading``) run before the handlers are in place.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

#: how far the running command got: "starting", "running", "stopping" (a signal is being handled),
#: "committing" (outputs being renamed into place) or "done"
phase = "starting"
_NAMES = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated (SIGTERM)"}


class Interrupted(BaseException):
    """^C or SIGTERM while the command runs (a BaseException, like KeyboardInterrupt: no ``except Exception``
    swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.exit_code = 128 + signum
        self.what = _NAMES.get(signum, f"signal {signum}")


def _say(line: str) -> None:
    try:
        os.write(2, (line + "\n").encode())
    except OSError:  # stderr closed: the exit code says it
        pass


#: how long the main thread has to unwind after a signal before the watchdog ends the process itself
WATCHDOG_S = 0.5
_watchdog: threading.Timer | None = None


def _handler(signum, frame):
    if phase == "stopping":  # a second signal while the first one unwinds: it is being handled
        return
    if phase == "running":
        _arm_watchdog(signum)
        raise Interrupted(signum)
    what = _NAMES.get(signum, f"signal {signum}")
    _say(f"ptzcal: {what}; no output file written" if phase == "starting"
         else f"ptzcal: {what} after its output was written")
    os._exit(128 + signum)


def _arm_watchdog(signum: int) -> None:
    """Python runs a handler between any two bytecodes, also inside a weakref callback or ``__del__``,
    where its exception is printed and dropped ("Exception ignored in ...") and the command would run on.
    So the handler also starts a timer: if the command has not begun to stop within WATCHDOG_S, the timer
    deletes the staged outputs itself and ends the process with the same line and exit code."""
    global _watchdog
    if _watchdog is None:
        _watchdog = threading.Timer(WATCHDOG_S, _stop_anyway, args=(signum,))
        _watchdog.daemon = True
        _watchdog.start()


def _stop_anyway(signum: int) -> None:
    if phase != "running":  # stopping (the main thread has it), or the outputs are being written / written
        return
    from ..io.atomic import discard_live_sessions

    discard_live_sessions()
    _say(f"ptzcal: {_NAMES.get(signum, f'signal {signum}')}; no output file written")
    os._exit(128 + signum)


def _unraisable(args) -> None:
    """``sys.unraisablehook``: an :class:`Interrupted` raised where Python cannot propagate it (a weakref
    callback inside the import system, a ``__del__``) would be printed as "Exception ignored in ..." with a
    traceback and dropped; the command is stopped here at once instead, with the watchdog's one line. Every
    other unraisable exception goes to Python's own hook."""
    if isinstance(args.exc_value, Interrupted):
        _stop_anyway(args.exc_value.signum)
        return  # not "running" (already stopping, or outputs being written): the main thread has the signal
    sys.__unraisablehook__(args)


def install() -> None:
    """Install the handlers (main thread only; a no-op elsewhere, e.g. inside a test runner's thread)."""
    if threading.current_thread() is not threading.main_thread():
        return
    sys.unraisablehook = _unraisable
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def set_phase(value: str) -> None:
    global phase
    phase = value


def hold():
    """Block SIGINT and SIGTERM (main thread; a no-op elsewhere) while the outputs are renamed into place, so
    that a signal is handled before the first rename or after the phase is "done"; returns what
    :func:`release` needs."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        return None
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    set_phase("committing")
    return previous


def release(previous) -> None:
    """Undo :func:`hold`: a signal that came meanwhile is handled now."""
    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def exit_now_if_threads_linger(code: int) -> None:
    """End the process with ``code`` at once when worker threads (OpenCV calls in a pool) are still running:
    the interpreter would wait for them (tens of seconds for a large image) before exiting."""
    if threading.active_count() > 1:
        end(code)


def main(argv=None):
    """The ``ptzcal`` console script: the handlers first, then the CLI (:func:`ptzcal.cli.main.main`), then the
    end of the process without Python's finalization (:func:`end`)."""
    install()
    from .main import main as run

    try:
        run(argv)
        code = 0
    except SystemExit as exc:
        code = exit_code(exc.code)
    end(code)


def exit_code(code) -> int:
    """The exit status of ``SystemExit(code)``, as Python computes it (a message is printed, status 1)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF
    _say(str(code))
    return 1


def end(code: int) -> None:
    """Flush the standard streams and end the process with ``code``, without Python's finalization: that
    resets the signal handlers to the defaults, so a ^C or SIGTERM in the process's last milliseconds killed
    it silently (exit -15, no line) after its output was written."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    os._exit(code)
