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


def test_mahalanobis_squared_is_the_sum_of_squares_in_each_axis_and_nan_where_singular():
    """For diagonal covariances d^2 is sum(e_i^2 / var_i); a singular or non-finite covariance gives NaN
    for its point alone."""
    from stereocal.numeric import mahalanobis_squared

    e = np.array([[1.0, 2.0, 3.0], [1.0, 1.0, 1.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])
    var = np.array([[1.0, 4.0, 9.0], [2.0, 2.0, 2.0], [1.0, 0.0, 1.0], [np.nan, 1.0, 1.0]])
    cov = np.stack([np.diag(v) for v in var])
    d2 = mahalanobis_squared(e, cov)
    assert np.allclose(d2[:2], [3.0, 1.5])
    assert np.isnan(d2[2:]).all()
