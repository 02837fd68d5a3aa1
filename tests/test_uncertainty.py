"""First-order propagation of pixel noise (stereocal.uncertainty): the Jacobians against finite
differences of the fits they differentiate, the covariance of reconstructed points against Monte
Carlo (coverage of the 95 % ellipsoids), and what it refuses."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from stereocal.camera import Distortion
from stereocal.correction import PaperOptions, fit_order_family, fit_paper_camera
from stereocal.errors import InputError
from stereocal.linear import fit_dlt
from stereocal.methods import LinearCamera, fit_method
from stereocal.scene import Scenario, generate
from stereocal.uncertainty import (CHI2_95, CameraUncertainty, camera_uncertainty, dlt_jacobian,
                                   mahalanobis_squared, point_covariances, residual_sigma)


@pytest.fixture(scope="module")
def small():
    d = generate(Scenario(n_test=0, spacing=25.0))
    return d, d.calibration.world, d.calibration.left


def _raw_m34(world, pixels):
    """The paper's DLT (eq. 5, m34 = 1) by plain least squares, written out here: the oracle."""
    n = len(world)
    Xh = np.column_stack([world, np.ones(n)])
    A = np.zeros((2 * n, 11))
    A[:n, 0:4], A[n:, 4:8] = Xh, Xh
    A[:n, 8:11], A[n:, 8:11] = -pixels[:, :1] * world, -pixels[:, 1:] * world
    scale = np.linalg.norm(A, axis=0)
    t = np.linalg.lstsq(A / scale, np.concatenate([pixels[:, 0], pixels[:, 1]]), rcond=None)[0] / scale
    return np.append(t, 1.0)


def _central_differences(f, pixels, h):
    n = len(pixels)
    cols = []
    for k in range(2 * n):
        plus, minus = pixels.copy(), pixels.copy()
        plus[k % n, k // n] += h
        minus[k % n, k // n] -= h
        cols.append((f(plus) - f(minus)) / (2 * h))
    return np.column_stack(cols)


def test_the_m34_jacobian_is_the_derivative_of_the_least_squares(small):
    """Against central differences of an independent least-squares solve: agreement to the differences'
    own round-off (error proportional to 1 / h, 5e-9 relative at h = 0.01 px)."""
    _, world, pixels = small
    M = fit_dlt(world, pixels, formulation="m34")
    J = dlt_jacobian(world, pixels, M, "m34")
    fd = np.sign(M[2, 3]) * _central_differences(lambda p: _raw_m34(world, p), pixels, 1e-2)
    assert np.abs(J - fd).max() < 1e-7 * np.abs(fd).max()
    assert np.abs(J[11]).max() == 0  # m34 is fixed


def test_the_normalised_jacobian_is_the_derivative_of_the_package_fit(small):
    """The normalised DLT differentiated with its normalisation held fixed: against the package's fit
    (which renormalises), to 1e-4 relative: the normalisation's own effect is second order."""
    _, world, pixels = small
    M = fit_dlt(world, pixels)
    J = dlt_jacobian(world, pixels, M, "normalized")
    fd = _central_differences(lambda p: fit_dlt(world, p).ravel(), pixels, 1e-2)
    assert np.abs(J - fd).max() < 1e-4 * np.abs(fd).max()


def test_the_paper_jacobian_is_the_derivative_of_steps_1_to_3(small):
    """d(vec M, a, b) / d(pixels) of the paper's method against central differences of the package's steps
    1-3 with the central points held fixed (their choice is discrete and not propagated)."""
    d, world, pixels = small
    size = d.scenario.image_size
    cam = fit_paper_camera(world, pixels, image_size=size, orders=(3, 3))
    unc = camera_uncertainty(cam, world, pixels, sigma=1.0)  # sigma 1: the covariance is J J^T

    def params(p):
        M1 = fit_dlt(world[cam.central], p[cam.central], formulation="m34")
        c = fit_order_family(world, p, [3], [3], image_size=size, options=PaperOptions(),
                             initial=(M1, cam.central)).camera(3, 3)
        return np.concatenate([c.M.ravel(), c.error_model.du.coef, c.error_model.dv.coef])

    fd = _central_differences(params, pixels, 1e-2)
    cov_fd = fd @ fd.T
    assert unc.n_polynomial == (16, 16) and unc.covariance.shape == (44, 44)
    assert np.abs(unc.covariance - cov_fd).max() < 1e-5 * np.abs(cov_fd).max()


def _coverage(method, draws, **options):
    base = Scenario(n_test=0, distortion_left=Distortion(), distortion_right=Distortion())
    inside, errors, covs = [], [], []
    for seed in range(draws):
        d = generate(replace(base, seed=seed))
        test = d.test.subset(np.arange(0, len(d.test), 15))
        model = fit_method(method, d.calibration, image_size=d.scenario.image_size, **options)
        uncs = [camera_uncertainty(cam, *d.calibration.view(c), d.scenario.noise_sigma)
                for c, cam in enumerate(model.cameras)]
        X, C = point_covariances(model, uncs, test.pixels)
        e = X - test.world
        inside.append(mahalanobis_squared(e, C) <= CHI2_95[3])
        errors.append(e)
        covs.append(C)
    E = np.stack(errors)
    empirical = np.einsum("sni,snj->nij", E - E.mean(0), E - E.mean(0)) / (draws - 1)
    ratio = np.trace(empirical, axis1=1, axis2=2) / np.trace(np.stack(covs).mean(0), axis1=1, axis2=2)
    return np.mean(inside), float(np.median(ratio))


def test_the_linear_models_ellipsoids_cover_95_percent():
    """Lens-free rig, 60 draws of 50 test points: the 95 % ellipsoids hold 93-97 % of the true points,
    widened here by the sampling error of 60 draws (the points of a draw share its calibration; notebook 09
    and the findings table pool 1,000 draws), and the Monte Carlo variance is the propagated one."""
    coverage, ratio = _coverage("linear", 60)
    assert 0.915 <= coverage <= 0.985
    assert 0.85 < ratio < 1.15


def test_the_paper_methods_ellipsoids_cover_95_percent():
    """The same for the paper's method at orders 4/4 (its central points as it picks them)."""
    coverage, ratio = _coverage("paper", 40, orders=(4, 4, 4, 4))
    assert 0.90 <= coverage <= 0.99
    assert 0.8 < ratio < 1.25


def test_an_uncertainty_round_trips_through_json_and_refuses_a_bad_one(small):
    _, world, pixels = small
    unc = camera_uncertainty(LinearCamera(fit_dlt(world, pixels)), world, pixels, 0.3)
    back = CameraUncertainty.from_dict(json.loads(json.dumps(unc.to_dict())), 12)
    assert np.allclose(back.covariance, unc.covariance, rtol=1e-12) and back.sigma == 0.3
    for bad, message in ((dict(unc.to_dict(), sigma=-1), "sigma"), (dict(unc.to_dict(), covariance=[[1.0]]), "12 x 12")):
        with pytest.raises(InputError, match=message):
            CameraUncertainty.from_dict(bad, 12)


def test_the_noise_estimate_counts_degrees_of_freedom(small):
    """sigma^2 = sum |r|^2 / (2N - p): exact for the truth's own residuals' scale; too few points refused."""
    d, world, pixels = small
    camera = LinearCamera(fit_dlt(world, pixels))
    r = pixels - camera.project(world)
    assert residual_sigma(camera, world, pixels, 11) == pytest.approx(np.sqrt((r ** 2).sum() / (2 * len(r) - 11)))
    with pytest.raises(InputError, match="no degree of freedom"):
        residual_sigma(camera, world[:6], pixels[:6], 12)
    with pytest.raises(InputError, match="sigma"):
        camera_uncertainty(camera, world, pixels, float("nan"))


def test_a_point_that_cannot_be_triangulated_gets_no_covariance(small):
    """A point seen along one ray (both observations at the same pixel of identical cameras is refused
    earlier; here one observation is far outside): NaN covariance for that row only, the others finite."""
    d, world, pixels = small
    model = fit_method("linear", d.calibration, image_size=d.scenario.image_size)
    uncs = [camera_uncertainty(cam, *d.calibration.view(c), 0.3) for c, cam in enumerate(model.cameras)]
    left, right = d.test.left[:5].copy(), d.test.right[:5].copy()
    left[2] = right[2] = np.nan
    X, C = point_covariances(model, uncs, [left, right])
    assert np.isnan(C[2]).all() and np.isfinite(C[[0, 1, 3, 4]]).all()


def test_covariances_of_many_points_are_computed_in_chunks_with_the_same_result(small, monkeypatch):
    """Chunks of 7 points give the covariances of one pass (to the finite differences' round-off),
    including a chunk that ends the array with fewer points."""
    import stereocal.uncertainty as U

    d, world, pixels = small
    model = fit_method("paper", d.calibration, image_size=d.scenario.image_size, orders=(3, 3, 3, 3))
    uncs = [camera_uncertainty(cam, *d.calibration.view(c), 0.3) for c, cam in enumerate(model.cameras)]
    pix = [p[:40] for p in d.test.pixels]
    X, C = point_covariances(model, uncs, pix)
    monkeypatch.setattr(U, "POINT_CHUNK", 7)
    X7, C7 = point_covariances(model, uncs, pix)
    assert np.allclose(X7, X, rtol=0, atol=1e-9)
    assert np.abs(C7 - C).max() <= 1e-4 * np.abs(C).max()
