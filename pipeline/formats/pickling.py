"""Pickling of the frozen records whose fields are read-only views.

A scene, its ``[fit]`` table and a peaks file are frozen dataclasses whose mappings are
:class:`types.MappingProxyType` (read-only, but not picklable) and whose arrays are
read-only (a pickled array comes back writeable). A process pool or a dask task needs them
pickled: :class:`PicklesReadOnlyFields` sends each read-only mapping as a plain dict and
each read-only array as an array, and rebuilds both read-only on arrival, so a record
equals itself after a round trip and is as read-only as before.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

__all__ = ["PicklesReadOnlyFields"]


class PicklesReadOnlyFields:
    """Mixin of a frozen dataclass (with a ``__dict__``) that pickles its read-only
    mappings and arrays: the state is ``(fields, mapping_names, read_only_names)``."""

    def __getstate__(self):
        fields = dict(vars(self))
        mappings = tuple(name for name, value in fields.items()
                         if isinstance(value, MappingProxyType))
        read_only = tuple(name for name, value in fields.items()
                          if isinstance(value, np.ndarray) and not value.flags.writeable)
        for name in mappings:
            fields[name] = dict(fields[name])
        return fields, mappings, read_only

    def __setstate__(self, state) -> None:
        fields, mappings, read_only = state
        for name in mappings:
            fields[name] = MappingProxyType(fields[name])
        for name in read_only:
            fields[name].setflags(write=False)
        for name, value in fields.items():
            object.__setattr__(self, name, value)
