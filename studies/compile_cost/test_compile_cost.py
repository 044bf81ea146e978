"""The compile-event arithmetic of the study: exclusive times of nested compiles."""

import pytest

from studies.compile_cost.compile_cost import exclusive_times, table


def test_a_compile_less_the_compiles_nested_in_it_is_its_exclusive_time():
    # outer 0-10 s types inner 2-5 and inner again 6-7; a second, unnested compile of inner 11-12
    events = [[True, 0.0, "outer"], [True, 2.0, "inner"], [False, 5.0, "inner"], [True, 6.0, "inner"],
              [False, 7.0, "inner"], [False, 10.0, "outer"], [True, 11.0, "inner"], [False, 12.0, "inner"]]
    out = exclusive_times(events)
    assert out["outer"] == pytest.approx([6.0, 10.0, 1])
    assert out["inner"] == pytest.approx([5.0, 5.0, 3])
    md = table({"cpu": 12.5, "functions": out})
    assert md.splitlines()[0] == "CPU 12.5 s; compile events 11.0 s over 4 compiles of 2 functions"
    assert md.index("`outer`") < md.index("`inner`")


@pytest.mark.parametrize("events, match", [([[False, 1.0, "f"]], "without its start"),
                                           ([[True, 0.0, "f"]], "never ended")])
def test_unpaired_events_are_refused(events, match):
    with pytest.raises(ValueError, match=match):
        exclusive_times(events)
