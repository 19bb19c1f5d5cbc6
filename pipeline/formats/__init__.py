"""File formats in and out: scene, peaks and result files, read, validated and written
atomically.

May import: :mod:`monofit.errors`, :mod:`monofit.models`.
"""
