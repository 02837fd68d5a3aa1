"""stereocal.numeric: helpers that must give numpy's values, cheaper."""

import numpy as np
import pytest

from stereocal.numeric import median_last_axis


@pytest.mark.parametrize("shape", [(1,), (2,), (7,), (300,), (3, 300), (81, 301), (2, 3, 4)])
def test_median_last_axis_is_numpys(shape):
    a = np.random.default_rng(len(shape) * 10 + shape[-1]).normal(size=shape)
    a.flat[::5] = a.flat[0]  # ties
    assert np.array_equal(median_last_axis(a), np.median(a, axis=-1))


def test_median_of_no_values_is_nan():
    assert np.isnan(median_last_axis(np.empty((2, 0)))).all() and median_last_axis(np.empty((2, 0))).shape == (2,)
