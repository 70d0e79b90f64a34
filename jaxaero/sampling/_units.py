r"""Unit strings of sampled parameters and sweep outcomes, and the units of their ratios.

A unit string is written as UDUNITS and CF write them, a product of powers separated by
spaces: ``"m"``, ``"m s-1"``, ``"s-1"``, ``"m2 s-2"``, ``"rad"``, ``"1"`` for a
dimensionless number, and ``""`` for a unit that is **unknown** (not the same as
``"1"``). pint reads them with the UDUNITS preprocessor of cf_xarray's registry
(``cf_xarray.units.units``). Only this product form is accepted, so that the unit of a
sensitivity ``∂ outcome / ∂ parameter`` can be written exactly (``ratio``).
"""

import re

UNKNOWN = ""
DIMENSIONLESS = "1"

_TERM = re.compile(r"([A-Za-z_]+)(-?[0-9]+)?")


def _powers(text: str) -> dict[str, int]:
    """``"m s-1"`` → ``{"m": 1, "s": -1}``; ``"1"`` → ``{}``. Assumes ``check_units`` passed."""
    if text == DIMENSIONLESS:
        return {}
    powers: dict[str, int] = {}
    for term in text.split():
        symbol, exponent = _TERM.fullmatch(term).groups()
        powers[symbol] = powers.get(symbol, 0) + int(exponent or 1)
    return powers


def _format(powers: dict[str, int]) -> str:
    """Positive powers first (in order), then negative ones; ``"1"`` when nothing is left."""
    terms = [(s, e) for s, e in powers.items() if e > 0] + [
        (s, e) for s, e in powers.items() if e < 0
    ]
    return " ".join(s if e == 1 else f"{s}{e}" for s, e in terms) or DIMENSIONLESS


def check_units(text, where: str) -> str:
    """``text`` if it is a unit string as the module describes, else a ``ValueError``.

    **Arguments:**

    - ``text``: e.g. ``"m s-1"``, ``"1"``, ``""`` (unknown).
    - ``where``: names the argument in the message, e.g. ``"sweep(outcomes=...) 'climb'"``.

    **Returns:** ``text`` with its spaces normalised (``"m  s-1"`` → ``"m s-1"``).
    """
    if not isinstance(text, str):
        raise ValueError(
            f"{where}: units must be a string such as 'm s-1' ('1' dimensionless, '' unknown); "
            f"got {type(text).__name__}."
        )
    text = " ".join(text.split())
    if text in (UNKNOWN, DIMENSIONLESS):
        return text
    if not all(_TERM.fullmatch(term) for term in text.split()):
        raise ValueError(
            f"{where}: units {text!r} are not a product of powers separated by spaces; write "
            "them as CF/UDUNITS do, e.g. 'm s-1' (not 'm/s'), 'm2 s-2', 'rad', '1' for "
            "dimensionless, '' if unknown."
        )
    return _format(_powers(text))


def ratio(numerator: str, denominator: str) -> str:
    """The unit of ``numerator / denominator`` (``ratio("m", "m s-1") == "s"``).

    Unknown (``""``) if either is unknown. Both must have passed ``check_units``.
    """
    if UNKNOWN in (numerator, denominator):
        return UNKNOWN
    powers = _powers(numerator)
    for symbol, exponent in _powers(denominator).items():
        powers[symbol] = powers.get(symbol, 0) - exponent
    return _format({s: e for s, e in powers.items() if e != 0})
