"""The answer of a fit as a table: value +- sd [95 % interval] with units, rounded by the
uncertainty, the verdict and what the fit held fixed; as text, CSV, LaTeX or JSON.

Rounding. The sd is the posterior's half central 68 % width, (q84 - q16) / 2 (the standard
deviation of a normal posterior). It is written to two significant digits, and the value
and the interval's ends to the same decimal place: 0.06300072 +- 0.00000086, 992.7518 +-
0.0045, 1200 +- 4500. A parameter the data do not constrain (its posterior as wide as its
prior) is written the same way where that leaves each of its numbers two significant digits
(a nuisance parameter with a narrow prior: 3785.8 +- 8.3 [3769.8, 3802.4], not 3800 +- 8.3
[3800, 3800]); where it would not (a prior over decades) each number has two significant
digits instead: 900 +- 4500 [36, 23000]. Values whose
decimal place lies beyond 1e-8, or that reach 1e7, are
written as (mantissa +- sd)e<exponent> with the same rule on the mantissa. A sd of zero (or
not finite) writes the value to six significant digits.

Only the standard library and :mod:`monofit.formats` are imported here (``monofit show``
answers without the numerical stack).
"""
from __future__ import annotations

import csv
import io
import json
import math

from ..formats.parameters import PARAMETER_TABLE
from ..formats.record import FitRecord, ParameterEstimate

__all__ = ["FORMATS", "decimals_for", "format_answer", "round_to", "rounded_row",
           "set_by_tie", "significant", "unconstrained_decimals"]

#: ``monofit show --format`` choices.
FORMATS = ("text", "csv", "latex", "json")
_SCIENTIFIC_BELOW = 1e-8
_SCIENTIFIC_FROM = 1e7


def decimals_for(sd: float) -> int | None:
    """Decimal places that write `sd` to two significant digits (negative: tens, hundreds);
    None for a sd that is zero or not finite."""
    if not (math.isfinite(sd) and sd > 0):
        return None
    decimals = 1 - math.floor(math.log10(sd))
    if round(sd, decimals) >= 10.0 ** (2 - decimals):   # 99.6 -> 100: one digit more
        decimals -= 1
    return decimals


def unconstrained_decimals(sd: float, numbers) -> int | None:
    """The decimal place of an unconstrained parameter's row: the sd's
    (:func:`decimals_for`) where each of `numbers` (the value and the interval's ends) keeps
    two significant digits there; None (each number to two significant digits,
    :func:`significant`) where one would not (a sd wider than a value rounds it to 0) or
    the sd is zero or not finite."""
    decimals = decimals_for(sd)
    if decimals is None:
        return None
    for value in numbers:
        if not math.isfinite(value) or value == 0:
            return None
        if math.floor(math.log10(abs(value))) + decimals < 1:   # fewer than two digits
            return None
    return decimals


def round_to(value: float, decimals: int) -> str:
    """`value` rounded to `decimals` places as text (no exponent; whole numbers for
    decimals <= 0)."""
    if decimals > 0:
        return f"{value:.{decimals}f}"
    return f"{round(value, decimals):.0f}"


def rounded_row(estimate: ParameterEstimate) -> dict[str, str]:
    """The texts of one parameter: ``value``, ``sd``, ``low``, ``high`` (the 95 % interval)
    and ``scale`` (``""``, or ``"e-12"`` for a row written with an exponent)."""
    sd = estimate.sd
    numbers = {"value": estimate.median, "low": estimate.q02_5, "high": estimate.q97_5}
    decimals = decimals_for(sd)
    if not estimate.constrained:
        decimals = unconstrained_decimals(sd, numbers.values())
        if decimals is None or 10.0 ** -decimals < _SCIENTIFIC_BELOW:
            # a prior over decades: each number to two significant digits (the sd's place
            # would round the lower end of the interval to 0)
            return {**{key: significant(value) for key, value in numbers.items()},
                    "sd": significant(sd), "scale": ""}
    if decimals is None:
        texts = {key: f"{value:.6g}" for key, value in numbers.items()}
        return {**texts, "sd": f"{sd:.2g}" if math.isfinite(sd) else "not known", "scale": ""}
    magnitude = max(abs(estimate.median), abs(estimate.q02_5), abs(estimate.q97_5))
    if 10.0 ** -decimals >= _SCIENTIFIC_BELOW and magnitude < _SCIENTIFIC_FROM:
        return {**{key: round_to(value, decimals) for key, value in numbers.items()},
                "sd": round_to(sd, decimals), "scale": ""}
    exponent = math.floor(math.log10(magnitude)) if magnitude > 0 else -decimals
    factor = 10.0 ** exponent
    mantissa_decimals = decimals + exponent
    texts = {key: round_to(value / factor, mantissa_decimals) for key, value in numbers.items()}
    return {**texts, "sd": round_to(sd / factor, mantissa_decimals), "scale": f"e{exponent}"}


def significant(value: float, digits: int = 2) -> str:
    """`value` to `digits` significant digits, without an exponent between 1e-4 and 1e7."""
    if not math.isfinite(value) or value == 0:
        return f"{value:g}"
    if 1e-4 <= abs(value) < _SCIENTIFIC_FROM:
        return round_to(value, digits - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{digits - 1}e}"


def set_by_tie(record: FitRecord) -> frozenset[str]:
    """The springs whose stated interval comes from the chosen parameterisation's tie, not
    from the peaks (``result.json``'s ``identifiability.not_identified``,
    :mod:`monofit.inference.identifiability`); empty where the check was not made."""
    check = record.document.get("identifiability") or {}
    return frozenset(check.get("not_identified") or ())


def _label(estimate: ParameterEstimate, tied: frozenset[str] = frozenset()) -> str:
    notes = [note for note, on in (("derived", estimate.derived),
                                   ("set by the tie", estimate.name in tied),
                                   ("not constrained", not estimate.constrained)) if on]
    return estimate.name + (f" ({', '.join(notes)})" if notes else "")


def _held_lines(record: FitRecord) -> list[str]:
    """What the fit held fixed, one line a group."""
    lines = []
    if record.held_fixed is None:
        lines.append("sphere, substrate, films: not recorded in this result (see its scene)")
    else:
        held = record.held_fixed
        for group in ("sphere", "substrate", "monolayer"):
            values = held.get(group) or {}
            lines.append(f"{group}: " + ", ".join(f"{key} = {_plain(value)}"
                                                    for key, value in values.items()))
        films = held.get("films") or []
        if not films:
            lines.append("films: none")
        for i, film in enumerate(films):
            lines.append(f"film {i + 1}: " + ", ".join(f"{key} = {_plain(value)}"
                                                       for key, value in film.items()))
    if record.fixed:
        lines.append("fit parameters: " + ", ".join(f"{key} = {_plain(value)}"
                                                     for key, value in record.fixed.items()))
    return lines


def _plain(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _text(record: FitRecord) -> str:
    rows = [("parameter", "value +- sd", "95 % interval", "unit")]
    tied = set_by_tie(record)
    for estimate in record.parameters:
        r = rounded_row(estimate)
        scale = f" ({r['scale']})" if r["scale"] else ""
        rows.append((_label(estimate, tied), f"{r['value']} +- {r['sd']}{scale}",
                     f"[{r['low']}, {r['high']}]{scale}", estimate.unit or "-"))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    table = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip()
             for row in rows]
    lines = [f"{record.scene}: model {record.model}, {record.parameterisation} "
             f"parameterisation; posterior: {record.posterior_message}", *table,
             f"verdict: {record.verdict.message}",
             "held fixed (taken as exact: the intervals are conditional on them):"]
    lines += [f"  {line}" for line in _held_lines(record)]
    return "\n".join(lines) + "\n"


def _csv(record: FitRecord) -> str:
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(["parameter", "unit", "value", "sd", "q02.5", "q97.5", "constrained",
                     "derived", "set_by_tie"])
    tied = set_by_tie(record)
    for estimate in record.parameters:
        r = rounded_row(estimate)
        scale = r["scale"]
        writer.writerow([estimate.name, estimate.unit, r["value"] + scale, r["sd"] + scale,
                         r["low"] + scale, r["high"] + scale,
                         str(estimate.constrained).lower(), str(estimate.derived).lower(),
                         str(estimate.name in tied).lower()])
    return stream.getvalue()


def _latex(record: FitRecord) -> str:
    lines = [r"\begin{tabular}{lll}", r"\hline",
             r"Parameter & Value & 95\,\% interval \\", r"\hline"]
    tied = set_by_tie(record)
    for estimate in record.parameters:
        r = rounded_row(estimate)
        info = PARAMETER_TABLE.get(estimate.name)
        label = info.latex if info is not None else estimate.name.replace("_", r"\_")
        unit = info.unit_latex if info is not None else ""
        scale = (r"\times 10^{%s}" % r["scale"][1:]) if r["scale"] else ""
        unit_text = rf"\,{unit}" if unit else ""
        if scale:
            value = rf"$({r['value']} \pm {r['sd']}){scale}{unit_text}$"
            interval = rf"$[{r['low']}, {r['high']}]{scale}{unit_text}$"
        else:
            value = rf"${r['value']} \pm {r['sd']}{unit_text}$"
            interval = rf"$[{r['low']}, {r['high']}]{unit_text}$"
        mark = r"\textsuperscript{\dag}" if estimate.name in tied else ""
        lines.append(rf"{label}{mark} & {value} & {interval} \\")
    lines += [r"\hline", r"\end{tabular}"]
    if tied:
        lines.append(r"% \dag: set by the parameterisation's tie, not measured by the "
                     "peaks (see the verdict)")
    held = "; ".join(_held_lines(record)).replace("_", r"\_")
    lines.append(f"% held fixed: {held}")
    lines.append(f"% verdict: {record.verdict.message}")
    return "\n".join(lines) + "\n"


def _json(record: FitRecord) -> str:
    parameters = []
    tied = set_by_tie(record)
    for estimate in record.parameters:
        r = rounded_row(estimate)
        scale = r["scale"]
        parameters.append({
            "name": estimate.name, "unit": estimate.unit, "median": estimate.median,
            "sd": estimate.sd, "q02.5": estimate.q02_5, "q97.5": estimate.q97_5,
            "constrained": estimate.constrained, "derived": estimate.derived,
            "set_by_tie": estimate.name in tied,
            "text": f"{r['value']}{scale} +- {r['sd']}{scale} "
                    f"[{r['low']}{scale}, {r['high']}{scale}]",
        })
    document = {"scene": record.scene, "model": record.model,
                "parameterisation": record.parameterisation, "parameters": parameters,
                "verdict": record.verdict.to_json(), "held_fixed": record.held_fixed,
                "fixed": record.fixed}
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def format_answer(record: FitRecord, fmt: str = "text") -> str:
    """The answer of `record` in `fmt` (one of :data:`FORMATS`; module docstring)."""
    writers = {"text": _text, "csv": _csv, "latex": _latex, "json": _json}
    if fmt not in writers:
        raise ValueError(f"format {fmt!r} is not one of {', '.join(FORMATS)}")
    return writers[fmt](record)
