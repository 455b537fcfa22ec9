"""Verification tolerances of the paper app's tables and the digits of a number that survive a tolerance.

A committed table is re-verified by re-running it on another machine (``docs/reproducibility.md``): each figure
must come back within its table's tolerance, and a table prints only the digits that survive it
(:func:`surviving`). ``tests/test_regeneration.py`` holds the committed tables to these tolerances.
"""

from __future__ import annotations

import math

__all__ = ["CHAOTIC_TOLERANCE", "TOLERANCE", "surviving"]

#: Verification tolerance (relative) of every controller figure in the report: a re-run on any x86-64 machine
#: must give each figure within it. The controllers' indices are the same bits on every x86-64 machine
#: (``docs/reproducibility.md``); the largest move measured across the C library's CPU variants is 6e-10 (CSW's
#: ITAE at 100 s, before the reference took its sine from ``dynamics.sincos``). Figures are printed to 5
#: significant digits, all of which survive it.
TOLERANCE = 1e-9
#: Verification tolerance (relative) of the runs that are chaotic (``Variant.chaotic``): VUFSW without the
#: projection, whose unbounded gains make the closed loop amplify a last-bit change of any input by about 10^9 in
#: 10 s (measured: over 12 changes of the reference's amplitude by one or a few ulps, and glibc's other CPU variant
#: of ``exp``, its indices move by up to 6.4 %, at 20 s and at 100 s). Their figures are printed only to the
#: digits that survive it.
CHAOTIC_TOLERANCE = 0.2


def surviving(v: float, rtol: float = TOLERANCE, digits: int = 5, *, sign: bool = False) -> str:
    """``v`` to ``digits`` significant digits (numbers of ``1e4`` and more: every integer digit), and to no digit
    below what its tolerance ``|v| rtol`` leaves standing: the lowest digit printed is worth more than ``|v| rtol``.
    ``sign`` prints a leading ``+`` for positive numbers."""
    if math.isnan(v):
        return "NaN"
    if math.isinf(v) or v == 0:
        return f"{v:+g}" if sign else f"{v:g}"
    top = math.floor(math.log10(abs(v)))
    low = top - digits + 1 if abs(v) < 1e4 else 0  # the lowest digit the format alone prints
    floor = math.floor(math.log10(abs(v) * rtol)) + 1 if rtol > 0 else low  # lowest digit worth more than |v| rtol
    plus = "+" if sign else ""
    if floor <= low:
        return f"{v:{plus}.{digits}g}" if abs(v) < 1e4 else f"{v:{plus}.0f}"
    rounded = round(v, -floor)
    if rounded == 0:
        return f"{0.0:{plus}.{max(0, -floor)}f}"
    return f"{rounded:{plus}.{max(0, -floor)}f}"
