"""The benchmark scenes (``scenes/*.toml``) and their committed peaks (``peaks/*.csv``),
shipped with monofit as package data (:func:`monofit.benchmark_files`)."""
