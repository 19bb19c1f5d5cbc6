"""Inference: parameters and priors, visibility, likelihood, least squares, posterior,
model and parameterisation choice, and the whole fit, in memory.

May import: :mod:`monofit.errors`, :mod:`monofit.models`, :mod:`monofit.formats`.
"""
