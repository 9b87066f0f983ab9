"""The paper's printed values: loader for the single transcription of every number the
paper prints in its tables and in the results prose (``harvester_sim/data/paper_values.json``).

Nothing else in the tree should copy a printed number; read it from here.

* :func:`load` returns the whole transcription (cached). Top-level keys are the table
  labels ``"tab:modes"``, ``"tab:flutter"``, ``"tab:linear"``, ``"tab:romfom"``,
  ``"tab:basis"``, ``"tab:coupling"`` and ``"text"`` (numbers in the prose of Sections
  3-5, each ``{"value": ..., "where": "sec 5.x"}``, sometimes with a ``"note"``); ``"_doc"``
  is a description, not a table. Every printed value is a string exactly as printed;
  ``null``/``None`` marks a cell the paper leaves empty.
* :class:`Printed` wraps one printed string and decides whether a computed float agrees
  with it to the printed precision.
* :func:`printed` looks a value up by path, e.g. ``printed("tab:linear", "rows", 0, "fom")``
  or ``printed("text", "baseline_flutter")``.

Standard library only (no numpy), so it can be imported anywhere.
"""
from __future__ import annotations

import json
import math
import re
from decimal import Decimal, InvalidOperation
from functools import lru_cache
from importlib import resources
from typing import Any

__all__ = ["load", "Printed", "printed"]

_DATA_PACKAGE = "harvester_sim.data"
_DATA_FILE = "paper_values.json"

# optional sign, digits, optional fraction, optional exponent
_NUMBER = re.compile(r"^([+-]?)(\d+)(?:\.(\d*))?(?:[eE]([+-]?\d+))?$")


@lru_cache(maxsize=1)
def load() -> dict:
    """The whole transcription, parsed once. Treat the returned dict as read-only."""
    text = resources.files(_DATA_PACKAGE).joinpath(_DATA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


class Printed:
    """One number as the paper prints it.

    ``text`` is the printed string (e.g. ``"+46.39"``, ``"-0.30000"``, ``"9.35e-5"``),
    ``value`` its float. Fixed-point strings are compared to a computed value by rounding
    it to the same number of decimals, scientific strings by rounding it to the same
    number of significant digits. A leading ``+`` is ignored and ``-0.00`` equals
    ``0.00``.

    ``decimals`` is the power of ten of the last printed place, negated (``"6.3246"`` ->
    4, ``"9.35e-5"`` -> 7, ``"104"`` -> 0), and ``tolerance`` half a unit in that place.
    """

    __slots__ = ("text", "value", "scientific", "significant", "decimals", "tolerance", "_exact")

    def __init__(self, text: str | Printed):
        if isinstance(text, Printed):
            text = text.text
        if not isinstance(text, str):
            raise TypeError(f"a printed value is a string, not {type(text).__name__}: {text!r}")
        m = _NUMBER.match(text.strip())
        if m is None:
            raise ValueError(f"not a printed number: {text!r}")
        sign, whole, frac, exp = m.groups()
        frac = frac or ""
        self.text = text
        self.scientific = exp is not None
        self._exact = Decimal((sign if sign == "-" else "") + whole + ("." + frac if frac else "")
                              + (f"e{exp}" if exp is not None else ""))
        self.value = float(self._exact)
        if self.scientific:
            # significant digits of the mantissa (leading zeros excluded)
            whole_digits = whole.lstrip("0")
            self.significant = max(1, len(whole_digits + frac) if whole_digits
                                   else len(frac.lstrip("0")))
            self.decimals = len(frac) - int(exp)
        else:
            self.significant = None
            self.decimals = len(frac)
        self.tolerance = 0.5 * 10.0 ** (-self.decimals)

    def _format(self, computed: float) -> Decimal:
        if self.scientific:
            return Decimal(format(computed, f".{self.significant - 1}e"))
        return Decimal(format(computed, f".{self.decimals}f"))

    def agrees(self, computed: float) -> bool:
        """True when ``computed``, rounded to the printed precision, equals the printed value."""
        try:
            computed = float(computed)
        except (TypeError, ValueError):
            return False
        if not math.isfinite(computed):
            return False
        try:
            return self._format(computed) == self._exact  # Decimal: -0.00 == 0.00
        except InvalidOperation:
            return False

    def __float__(self) -> float:
        return self.value

    def __repr__(self) -> str:
        return f"Printed({self.text!r})"

    def __str__(self) -> str:
        return self.text

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, Printed) and other.text == self.text

    def __hash__(self) -> int:
        return hash(self.text)


def printed(table: str, *path: str | int) -> Printed:
    """The printed value at ``load()[table][path[0]][path[1]]...`` as a :class:`Printed`.

    A ``"text"`` entry (``{"value": ..., "where": ...}``) is unwrapped automatically, so
    ``printed("text", "baseline_flutter")`` works.
    """
    node: Any = load()[table]
    for key in path:
        node = node[key]
    if isinstance(node, dict) and "value" in node:
        node = node["value"]
    if node is None:
        raise ValueError(f"{table} {path}: the paper prints no value here")
    return Printed(node)
