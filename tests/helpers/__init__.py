"""Shared test helpers (one package, ``helpers``, on the tests' path: pyproject.toml's
``pythonpath``): scenes and cases, the paper's determinants written out (``reference``),
the page checks, the checkout's paths; and benchmark scripts that print numbers
(``python tests/helpers/bench_NAME.py``)."""
