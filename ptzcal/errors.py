"""ptzcal's error types.

Every failure that is the user's data or the user's request (not a bug) raises a subclass of
:class:`PtzcalError`. The CLI turns these into one line on stderr and exit code 1; with
``--debug`` it shows the traceback.

Example
-------
>>> from ptzcal.errors import InputError
>>> str(InputError("expected 5 columns, got 4", source="rig.txt", line=3))
'rig.txt:3: expected 5 columns, got 4'
"""

from __future__ import annotations


class PtzcalError(Exception):
    """Base class of every error ptzcal raises on purpose.

    ``source`` names the file (or ``<stdin>``) the bad value came from, ``line`` the 1-based line
    and ``key`` the YAML key, when known; all are folded into the message.
    """

    def __init__(self, message: str, *, source: str | None = None, line: int | None = None,
                 key: str | None = None):
        self.reason = message
        self.source = source
        self.line = line
        self.key = key
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.source is not None:
            where = str(self.source)
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        key = f"key '{self.key}': " if self.key else ""
        return f"{where}{key}{self.reason}"

    def with_source(self, source: str) -> PtzcalError:
        """Return the same error naming ``source`` (used by readers that learn the file late)."""
        if self.source is None:
            self.source = source
            self.args = (self._format(),)
        return self

    def __str__(self) -> str:  # keep in sync after with_source
        return self._format()


class InputError(PtzcalError, ValueError):
    """The input is malformed: wrong shape, not finite, unparsable, missing key."""


class DegenerateDataError(PtzcalError, ValueError):
    """The input is well-formed but does not determine the answer (coplanar points, one rotation axis...)."""


class EstimationError(PtzcalError, RuntimeError):
    """An estimator ran but its answer cannot be trusted (model does not fit, did not converge)."""


class PtzcalWarning(UserWarning):
    """A result was produced but the user should know something about it (the CLI prints one line)."""
