"""Hypothesis strategies of the fuzz suite: the values a hostile but fair user types."""

import math
import os

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: Settings of every fuzz test: modest and deterministic for CI; no deadline (numba compiles).
#: A deeper local run: CHATTER_FUZZ_EXAMPLES=500 python -m pytest tests/fuzz (random, not derandomized).
_DEEP = int(os.environ.get("CHATTER_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=_DEEP or 40, deadline=None, derandomize=not _DEEP,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

#: Numbers a hostile but fair user types: ordinary, extreme, signed, non-finite.
NUMBERS = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, 1e-50, 1e50, 1e-12, 1e12, math.inf, -math.inf,
                     math.nan, 0.01, 0.5, 2.0, 100.0]),
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.floats(min_value=1e-4, max_value=1e3),
)
TEXT = st.one_of(NUMBERS.map(repr), st.sampled_from(["", "abc", "1,,1", "1;1", "0x10", "1e", "--", "1,2", "nan,1",
                                                     " ", "1 2", "inf"]))
COEFFS = st.one_of(st.lists(st.sampled_from([0.0, 1.0, -1.0, 0.01, 2.0, 1e-20, 1e20, 1e300]), min_size=1, max_size=4),
                   st.just([]))
