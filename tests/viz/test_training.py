"""biped.viz.training: a run's end value, by hand."""

from __future__ import annotations

import math
import warnings

import numpy as np

from biped.viz.training import final_value


def test_final_value_is_the_mean_of_the_last_rows_skipping_nan():
    values = np.array([100.0, 1.0, np.nan, 2.0, 3.0, np.nan, 6.0])
    assert final_value(values) == (2.0 + 3.0 + 6.0) / 3          # the last 5 rows: nan, 2, 3, nan, 6
    assert final_value(values, last=2) == 6.0
    assert final_value(values, last=100) == (100 + 1 + 2 + 3 + 6) / 5


def test_final_value_of_rows_without_a_value_is_nan_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(final_value(np.array([1.0, np.nan, np.nan]), last=2))
        assert math.isnan(final_value(np.array([])))
