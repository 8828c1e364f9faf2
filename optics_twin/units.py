"""Numbers with units in a beamline file: ``"30 m"``, ``"3 mrad"``, ``"0.5 um"``.

A bare number keeps the file's units (mm for lengths, degrees for angles). A string is a number and a
unit separated by optional spaces, parsed strictly: the unit must be one of those below and of the
field's kind (a length field refuses ``"3 mrad"``), and nothing else may follow. The value is converted
once, when the file is read; everything downstream sees mm and degrees.
"""

from __future__ import annotations

import math
import re

LENGTH_UNITS = {"nm": 1e-6, "um": 1e-3, "µm": 1e-3, "mm": 1.0, "cm": 10.0, "m": 1000.0, "km": 1e6}
"""Length units and their size in mm."""

ANGLE_UNITS = {
    "deg": 1.0,
    "rad": 180.0 / math.pi,
    "mrad": 0.18 / math.pi,
    "urad": 1.8e-4 / math.pi,
    "µrad": 1.8e-4 / math.pi,
    "nrad": 1.8e-7 / math.pi,
    "arcmin": 1.0 / 60.0,
    "arcsec": 1.0 / 3600.0,
}
"""Angle units and their size in degrees."""

_KINDS = {"length": (LENGTH_UNITS, "mm"), "angle": (ANGLE_UNITS, "degrees")}
_QUANTITY = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-zµ]+)\s*$")


def parse_quantity(value: object, kind: str) -> object:
    """``value`` in the file's unit of ``kind`` ("length": mm, "angle": degrees).

    Numbers and anything that is not a string pass unchanged (the schema's own checks judge them); a
    string must be ``"<number> <unit>"`` with a unit of that kind, else ``ValueError`` says what is allowed.
    """
    if not isinstance(value, str):
        return value
    units, bare = _KINDS[kind]
    match = _QUANTITY.match(value)
    allowed = ", ".join(units)
    if match is None and _is_number(value):
        raise ValueError(
            f"a number is needed, got the string {value!r} (write numbers without quotes, or with a unit: "
            f"'{value.strip()} {bare.removesuffix('rees')}')"
        )
    if match is None:
        raise ValueError(
            f"{value!r} is not a number with a unit: write a bare number ({bare}) or a number and one of {allowed}"
        )
    number, unit = float(match.group(1)), match.group(2)
    if unit not in units:
        other = next((k for k, (u, _) in _KINDS.items() if unit in u), None)
        what = f"{unit!r} is a unit of {other}, and this field is a {kind}" if other else f"unknown unit {unit!r}"
        raise ValueError(f"{value!r}: {what}; use a bare number ({bare}) or one of {allowed}")
    return number * units[unit]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
