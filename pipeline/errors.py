"""Errors raised by the pipeline at its edge with the outside world."""

__all__ = ["FitError", "InputError"]


class InputError(ValueError):
    """Input a user wrote (a scene file, a peaks file, a command-line value) cannot be used.

    The message names the file (or option), the dotted key and the offending value, so that
    the command line can print it as is: one line, no traceback.
    """


class FitError(RuntimeError):
    """The fitting method itself failed: least squares that did not converge, or a
    likelihood that no parameter set within the bounds makes finite. The command line exits
    with status 1 and prints the message."""
