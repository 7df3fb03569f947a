"""The studies' number formatter and text-table layout."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tescharge.reporting import number, text_table


@pytest.mark.parametrize("value, spec, want", [
    (3.14159, ".2f", "3.14"), (1234.5, ".0f", "1234"), (0.5, "+.2f", "+0.50"), (7, "", "7"),
    (None, ".2f", "n/a"), (math.nan, ".2f", "n/a"), (np.float64("inf"), ".1f", "n/a"), (np.float32(2.5), ".1f", "2.5"),
])
def test_number(value, spec, want):
    assert number(value, spec) == want


def test_number_default_and_missing_word():
    assert number(1 / 3) == "0.3333" and number(None, missing="-") == "-"


def test_text_table_aligns_every_line_to_the_header():
    lines = text_table([("strategy", "<10"), ("T0 °C", ">7"), ("days", ">5")],
                       [["fixed", number(7.333, ".2f"), 29], ["conventional", "6.00", 43]], indent="  ", rule="-")
    assert lines[0] == "  strategy    T0 °C days"
    assert lines[1] == "  " + "-" * 22
    assert lines[2] == "  fixed        7.33   29"
    assert lines[3].startswith("  conventional")  # a cell wider than its column widens its own line only
    assert all(line.startswith("  ") for line in lines)


def test_text_table_refuses_a_row_of_the_wrong_length():
    with pytest.raises(ValueError, match="a row of 1 cells for 2 columns"):
        text_table([("a", "<3"), ("b", ">3")], [["x"]])
