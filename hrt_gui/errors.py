"""Exception types shared by the whole package.

Every error caused by something the user supplied (a file, a parameter, a command-line
argument) is an :class:`InputError`. The CLI prints its message as one line and exits 2;
the GUI shows it in a dialog and keeps running. Messages always name *what* is wrong and
*where* (file, line, key or argument).
"""

from __future__ import annotations

from pathlib import Path


class HrtError(Exception):
    """Base class of all errors raised deliberately by hrt_gui."""


class InputError(HrtError, ValueError):
    """Bad user input: a malformed file, an invalid parameter, an impossible request.

    Parameters
    ----------
    reason
        What is wrong, phrased for an operator ("column 'force_N' is missing").
    source
        The file (or other input) at fault, if any.
    location
        Where in the source: ``"line 12"``, ``"key 'A1'"``, ``"column 3"``.
    """

    def __init__(
        self, reason: str, source: str | Path | None = None, location: str | None = None
    ) -> None:
        self.reason = reason
        self.source = None if source is None else str(source)
        self.location = location
        super().__init__(self._format())

    def _format(self) -> str:
        where = ", ".join(part for part in (self.source, self.location) if part)
        return f"{where}: {self.reason}" if where else self.reason


class UnsafeDriveError(InputError):
    """A drive signal failed the safety check and was not written."""


class WriteError(InputError):
    """A file could not be written (full disk, quota, read-only, permission).

    The message names the file and the cause in one line; the previous file, if any,
    is unchanged and no temporary file is left behind (:mod:`hrt_gui.io.atomic`).
    """


class RecordContentError(InputError):
    """A record lacks what a processing step needs (no steady state, no impact, ...)."""


class Cancelled(HrtError):
    """Raised inside long computations when the caller asked to stop."""
