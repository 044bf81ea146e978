"""Shared helpers of the HB tests."""

from decimal import ROUND_HALF_DOWN, ROUND_HALF_EVEN, Decimal


def printed(value: float, text: str, guard: bool = False) -> bool:
    """True iff ``value`` rounded to the digits of the printed ``text`` (e.g. "6.314e-3") equals it.

    ``guard=True``: double rounding, first to one extra digit (half-even), then half-down - the rule
    that reproduces every HB entry of 000's Tables II-III (see test_hb_solver.py).
    """
    d = Decimal(text)
    e = d.as_tuple().exponent
    x = Decimal(repr(float(value)))
    if guard:
        x = x.quantize(Decimal(1).scaleb(e - 1), rounding=ROUND_HALF_EVEN)
        return x.quantize(Decimal(1).scaleb(e), rounding=ROUND_HALF_DOWN) == d
    return x.quantize(Decimal(1).scaleb(e), rounding=ROUND_HALF_EVEN) == d
