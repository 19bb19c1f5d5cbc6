"""Reporting: figures (functions that return matplotlib Figures) and report pages (HTML and
Markdown).

May import: :mod:`monofit.errors`, :mod:`monofit.models`, :mod:`monofit.formats`,
:mod:`monofit.extraction`, :mod:`monofit.inference`, :mod:`monofit.studies`.
"""
