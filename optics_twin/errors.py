"""The project's errors: what a user did wrong, said in one line that names the file, element or option.

Every error a user can cause derives from :class:`OpticsTwinError` (a ``ValueError``), and every command
line tool turns one into its message on stderr and exit status 2 through :func:`exit_on_error`, never a
traceback. Programming errors stay ordinary exceptions.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import TypeVar


class OpticsTwinError(ValueError):
    """Something the user gave (a file, an option, a checkpoint) that cannot be used; the message says why."""


class BeamlineError(OpticsTwinError):
    """A beamline file that cannot be used; the message names the file, the element and the field."""


class CheckpointError(OpticsTwinError):
    """An agent, surrogate or run file that cannot be used with what it is asked to work with."""


class DataError(OpticsTwinError):
    """A dataset or profile file (samples, a slope-error profile) that cannot be read as documented."""


class UsageError(OpticsTwinError):
    """Command-line options that cannot be used together, or out of their range."""


def error_exit(error: OpticsTwinError) -> int:
    """Print the error's one-line message on stderr as ``error: ...`` and return the exit status, 2."""
    print(f"error: {error}", file=sys.stderr)
    return 2


F = TypeVar("F", bound=Callable[..., int])


def exit_on_error(main: F) -> F:
    """Wrap a CLI ``main`` so that an :class:`OpticsTwinError` prints its message and returns 2."""

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except OpticsTwinError as error:
            return error_exit(error)

    return wrapper  # type: ignore[return-value]
