"""Errors raised by the forward models."""

__all__ = ["DispersionError"]


class DispersionError(RuntimeError):
    """A dispersion solver could not give a trustworthy answer.

    Raised instead of returning NaN or dropping a root: the message says at which
    wavenumber (and, where known, which frequency interval) the method failed and why.
    """
