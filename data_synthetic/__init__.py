"""The benchmark scenes (``scenes/*.toml``) and their committed peaks (``peaks/*.csv``),
shipped with monofit as package data (:func:`monofit.benchmark_files`): the ideal group here,
the realistic group in ``realistic/scenes`` and ``realistic/peaks``
(:data:`monofit.formats.benchmarks.BENCHMARK_GROUPS`)."""
