"""Which spreads of a disordered monolayer each consumer of a scene models: one table, one
refusal.

A monolayer's spreads (`monofit.models.Monolayer.stiffness_spread`, s_K, the sd of ln K
among the contacts, and `diameter_spread`, s_D, the sd of ln D) are modelled by some parts
of monofit and not by others. A part that cannot model a spread must refuse it, naming the
scene key and its value, rather than ignore it silently. :data:`SPREAD_SUPPORT` says, for
every consumer, which spreads it models and under which conditions (isolated spheres, a bare
half-space), with the reason a scene is refused; :func:`refuse_spreads` applies that row.

========  =======================================  ==========  ============
consumer  models                                   isolated    bare
========  =======================================  ==========  ============
scene     stiffness_spread, diameter_spread        required    --
fit       stiffness_spread, diameter_spread        required    required
synth     none (branches of identical spheres)     --          --
========  =======================================  ==========  ============

Why. The loader (``scene``) takes spreads of isolated spheres only: the coherent-potential
average of touching spheres (:mod:`monofit.models.cpa`) costs about a second a frequency, too
slow for the frequency grid of a simulated trace; for isolated spheres the exact dilute
average (:mod:`monofit.models.ensemble`) is what ``monofit synth-traces`` simulates. The fit
broadens the lines of isolated spheres on a bare half-space
(:func:`monofit.models.broadening.broadened_lines`), by a stiffness spread; a diameter spread
is fitted as the stiffness spread that makes the same lines to first order,
s = sqrt(s_K^2 + (7/3)^2 s_D^2)
(:func:`monofit.models.ensemble.equivalent_stiffness_spread`). Synthetic peaks
(``monofit synth``) are the branches of identical spheres.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ..errors import InputError

__all__ = ["SPREAD_KEYS", "SPREAD_SUPPORT", "SpreadSupport", "nonzero_spreads",
           "refuse_spreads"]

#: The scene keys of a monolayer's spreads and the :class:`~monofit.models.Monolayer`
#: attribute each sets, in the order they are checked.
SPREAD_KEYS = (("contact.stiffness_spread", "stiffness_spread"),
               ("sphere.diameter_spread", "diameter_spread"))


@dataclass(frozen=True)
class SpreadSupport:
    """What one consumer of a scene models of its spreads.

    Parameters
    ----------
    consumer : str
        Its name in :data:`SPREAD_SUPPORT`.
    spreads : tuple of str
        The spreads (Monolayer attributes of :data:`SPREAD_KEYS`) it models.
    isolated_only, bare_only : bool
        It models them for isolated spheres only, on a bare half-space only.
    unsupported : Mapping of str to str
        Why it refuses each spread it does not model (the end of the message).
    interacting, coated : str
        Why it refuses a spread of touching spheres, on a coated substrate (format fields:
        ``{spread}``, the spread's name in words).
    """

    consumer: str
    spreads: tuple[str, ...]
    isolated_only: bool = False
    bare_only: bool = False
    unsupported: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    interacting: str = ""
    coated: str = ""


_WORDS = {"stiffness_spread": "stiffness spread", "diameter_spread": "diameter spread"}
_SYNTH = ("synthetic peaks are the branches of identical spheres and would ignore the "
          "spread; simulate the scene's traces (monofit synth-traces), whose lines are the "
          "ensemble's")

#: Consumer -> what it models of the spreads (module docstring for the table and the why).
SPREAD_SUPPORT: Mapping[str, SpreadSupport] = MappingProxyType({
    "scene": SpreadSupport(
        "scene", ("stiffness_spread", "diameter_spread"), isolated_only=True,
        interacting=("scenes take a spread for isolated spheres only (monolayer.interacting "
                     "= false): the coherent-potential average of touching spheres "
                     "(monofit.models.response, elastic-discrete) is not yet fast enough for "
                     "simulated traces")),
    "fit": SpreadSupport(
        "fit", ("stiffness_spread", "diameter_spread"), isolated_only=True, bare_only=True,
        interacting=("the fit models a {spread} for isolated spheres only (interacting "
                     "disordered spheres need an effective-medium average); remove it to fit "
                     "a homogeneous monolayer"),
        coated=("the fit models a {spread} on a bare half-space only (no "
                "[[substrate.layers]] films); remove it to fit a homogeneous monolayer")),
    "synth": SpreadSupport(
        "synth", (), unsupported=MappingProxyType(
            {"stiffness_spread": _SYNTH, "diameter_spread": _SYNTH})),
})


def nonzero_spreads(monolayer) -> list[tuple[str, float]]:
    """The spreads of `monolayer` that are not zero, as (dotted scene key, value), in the
    order of :data:`SPREAD_KEYS`."""
    return [(key, value) for key, attribute in SPREAD_KEYS
            if (value := getattr(monolayer, attribute)) > 0]


def refuse_spreads(consumer: str, monolayer, source: str, *,
                   asked: Mapping[str, str] | None = None,
                   isolated: bool | None = None) -> None:
    """Raise InputError for the first spread of `monolayer` that `consumer` cannot model.

    Parameters
    ----------
    consumer : str
        A key of :data:`SPREAD_SUPPORT`.
    monolayer : monofit.models.Monolayer
    source : str
        The file, for the message.
    asked : Mapping of str to str, optional
        Spreads the consumer is asked to model although the monolayer's is zero (the fit's
        ``[fit.stiffness_spread]`` table), attribute -> how the message names the request.
    isolated : bool, optional
        Whether the spheres are isolated; default `monolayer.is_isolated` (the loader
        passes the scene's ``monolayer.interacting``).

    Raises
    ------
    InputError
        ``"{source}: {key} = {value}: {reason}"`` (or ``"{source}: {request}: {reason}"``
        for an `asked` spread), the reason from the consumer's row.
    """
    support = SPREAD_SUPPORT[consumer]
    asked = asked or {}
    isolated = monolayer.is_isolated if isolated is None else isolated
    for key, attribute in SPREAD_KEYS:
        value = getattr(monolayer, attribute)
        if not (value > 0 or attribute in asked):
            continue
        label = f"{key} = {value!r}" if value > 0 else asked[attribute]
        if attribute not in support.spreads:
            reason = support.unsupported[attribute]
        elif support.isolated_only and not isolated:
            reason = support.interacting
        elif support.bare_only and monolayer.layers:
            reason = support.coated
        else:
            continue
        raise InputError(f"{source}: {label}: {reason.format(spread=_WORDS[attribute])}")
