"""Studies: synthetic data, batches of fits on a dask cluster, calibration and benchmarks.

May import: :mod:`monofit.errors`, :mod:`monofit.models`, :mod:`monofit.formats`,
:mod:`monofit.extraction`,
:mod:`monofit.inference`.
"""
