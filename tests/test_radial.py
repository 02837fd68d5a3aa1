"""The radial first step (stereocal/radial.py, issue 28): Tsai's radial alignment constraint in linear form.

Expected values come from elsewhere than the code under test: the true cameras of the synthetic rig
(exact recovery on a lens of the method's own factor family), the readable reference
(stereocal/reference.py, written point by point with another pixel scale), finite differences of the
fit (its Jacobian), a Monte Carlo of pixel noise (its covariance), and a moved and rescaled world frame
(invariance).
"""

from __future__ import annotations

import numpy as np
import pytest

from stereocal import reference as ref
from stereocal.camera import Distortion, project
from stereocal.correction import PaperCamera, PaperOptions, fit_paper_camera
from stereocal.errors import DegenerateConfigurationError, InputError
from stereocal.linear import normalize_projection
from stereocal.methods import camera_from_dict, fit_method
from stereocal.radial import (CENTRE_DETERMINED, FACTOR_TERMS, MIN_RADIAL_POINTS, alignment_system, estimate_centre,
                              fit_radial_alignment, radial_jacobian)
from stereocal.scene import Scenario, generate
from stereocal.uncertainty import camera_uncertainty, point_covariances

RTOL = 1e-9


def relative(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.abs(a - b).max() / np.abs(b).max())


def same_camera(A, B) -> float:
    """Discrepancy of two projection matrices up to scale and sign (both to ``|m3| = 1``, det > 0)."""
    return relative(normalize_projection(A), normalize_projection(B))


def family_lens(ideal, centre, c):
    """Observed pixels whose offset from ``centre`` times ``g(offset) = 1 + c . (x^2, y^2, x^4, x^2 y^2, y^4)``
    is the ideal offset (the inverse lens of (R2), in pixel offsets), by fixed-point iteration."""
    target = ideal - centre
    obs = target.copy()
    for _ in range(200):
        x, y = obs[:, 0], obs[:, 1]
        g = 1 + sum(ck * x**i * y**j for ck, (i, j) in zip(c, FACTOR_TERMS))
        obs = target / g[:, None]
    return obs + centre


@pytest.fixture(scope="module")
def pinhole():
    return generate(Scenario(noise_sigma=0.0, n_test=0, distortion_left=Distortion(), distortion_right=Distortion()))


@pytest.fixture(scope="module")
def default():
    return generate(Scenario(n_test=0))


#: A strong lens of the family: 40-60 px at the corners of the 3026 x 2166 image, an aspect of its own.
FAMILY = np.array([3e-8, 2e-8, 1e-15, 2e-15, 1e-15])


@pytest.mark.parametrize("centre", [None, (1400.0, 1150.0)])
def test_exact_camera_from_a_lens_of_its_own_family(pinhole, centre):
    world = pinhole.calibration.view(0)[0]
    truth = pinhole.left.M
    size = pinhole.scenario.image_size
    e = np.asarray(size, dtype=float) / 2 if centre is None else np.asarray(centre)
    image = family_lens(project(truth, world), e, FAMILY)
    assert np.abs(image - project(truth, world)).max() > 30  # the lens matters: tens of pixels
    fit = fit_radial_alignment(world, image, e)
    assert same_camera(fit.M, truth) <= RTOL
    # the lens factor recovered too, in the scaled pixel of the fit: c_k s^(i+j)
    powers = np.array([i + j for i, j in FACTOR_TERMS])
    assert relative(fit.factor, FAMILY * fit.scale**powers) <= 1e-6


def test_a_wrong_centre_biases_it(pinhole):
    world = pinhole.calibration.view(0)[0]
    truth = pinhole.left.M
    e = np.asarray(pinhole.scenario.image_size, dtype=float) / 2
    image = family_lens(project(truth, world), e, FAMILY)
    assert same_camera(fit_radial_alignment(world, image, e + (20.0, 0.0)).M, truth) > 1e-4


def test_bias_under_the_default_lens_is_small_and_real():
    """Noise-free data of the default lens (Brown-Conrady with decentring p1, p2, principal point 4.5 px from the
    image centre): the constraint's direction of (p1', p2') is a few hundredths of a degree off and the camera
    centre a few millimetres; the issue's prototype measured 0.039 deg."""
    data = generate(Scenario(noise_sigma=0.0, n_test=0))
    world, image = data.calibration.view(0)
    e = np.asarray(data.scenario.image_size, dtype=float) / 2
    fit = fit_radial_alignment(world, image, e)
    truth = data.left.M
    Tw = fit.world_transform
    true_p = np.concatenate([truth[0] - e[0] * truth[2], truth[1] - e[1] * truth[2]]).reshape(2, 4) @ np.linalg.inv(Tw)
    true_p = true_p.ravel() / np.linalg.norm(true_p)
    angle = np.degrees(np.arccos(min(1.0, abs(true_p @ fit.p))))
    centre = -np.linalg.solve(fit.M[:, :3], fit.M[:, 3])
    offset = np.linalg.norm(centre - data.left.center)
    assert 0.001 < angle < 0.2, angle
    assert 0.1 < offset < 10.0, offset


def test_fast_path_equals_reference(default):
    size = default.scenario.image_size
    orders = (4, 4, 3, 5)
    fast = fit_method("radial", default.calibration, image_size=size, orders=orders)
    cameras = [ref.calibrate_camera(*default.calibration.view(c), size, orders[2 * c:2 * c + 2],
                                    formulation="normalized", first_step="radial") for c in range(2)]
    for f, r in zip(fast.cameras, cameras):
        assert f.first_step == "radial" and f.formulation == "normalized"
        assert np.array_equal(f.central, r.central)
        assert same_camera(f.M_initial, r.M_initial) <= RTOL
        assert same_camera(f.M, r.M) <= RTOL
    assert relative(ref.reconstruct(cameras, default.test.pixels), fast.reconstruct_points(default.test)) <= RTOL


def test_jacobian_matches_finite_differences(default):
    world, image = (a[::12] for a in default.calibration.view(1))
    e = np.asarray(default.scenario.image_size, dtype=float) / 2
    fit = fit_radial_alignment(world, image, e)
    J = radial_jacobian(world, image, fit)
    n, h = len(world), 1e-4
    for j in (0, 5, n + 3, 2 * n - 1):
        plus, minus = image.copy(), image.copy()
        plus[j % n, j // n] += h
        minus[j % n, j // n] -= h
        numeric = (project(fit_radial_alignment(world, plus, e).M, world)
                   - project(fit_radial_alignment(world, minus, e).M, world)) / (2 * h)
        # the analytic derivative of the projections through vec M (the gauge of M's scale drops out)
        grad = np.zeros((n, 2))
        Xh = np.column_stack([world, np.ones(n)])
        depth = Xh @ fit.M[2]
        dM = J[:, j].reshape(3, 4)
        for axis in range(2):
            grad[:, axis] = (Xh @ dM[axis] - (Xh @ fit.M[axis]) * (Xh @ dM[2]) / depth) / depth
        assert np.abs(grad - numeric).max() <= 1e-6 * np.abs(numeric).max() + 1e-9


def test_propagated_covariance_matches_monte_carlo():
    """The first-order covariance of reconstructed points (through the whole method at fixed orders, the
    calibration's share: the test pixels are exact) against the spread of 200 noisy calibrations of the
    lens-free rig. (M alone is not compared: M and the polynomials share a gauge, notebook 09.)"""
    base = generate(Scenario(noise_sigma=0.0, n_test=0, distortion_left=Distortion(), distortion_right=Distortion()))
    cal = base.calibration.subset(np.arange(0, len(base.calibration), 4))
    probe = base.test.subset([3, 40, 120])
    size = base.scenario.image_size
    sigma = 0.5
    model = fit_method("radial", cal, image_size=size, orders=(2, 2, 2, 2))
    uncs = [camera_uncertainty(c, *cal.view(k), sigma) for k, c in enumerate(model.cameras)]
    _, cov = point_covariances(model, uncs, probe.pixels, sigma_obs=0.0)
    rng = np.random.default_rng(28)
    draws = []
    for _ in range(200):
        noisy = cal.__class__(cal.world, *(p + rng.normal(0, sigma, p.shape) for p in cal.pixels))
        draws.append(fit_method("radial", noisy, image_size=size, orders=(2, 2, 2, 2)).reconstruct_points(probe))
    spread = np.std(np.array(draws), axis=0)
    predicted = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
    assert np.allclose(predicted, spread, rtol=0.2), (predicted, spread)


@pytest.mark.parametrize("shift, scale", [(1e4, 1.0), (0.0, 1e-3), (0.0, 1e3), (1e4, 1e-3)])
def test_the_camera_does_not_depend_on_the_world_frame(default, shift, scale):
    """Moving the world by up to 1e4 times the target's size and changing its unit leaves every projection and
    the whole method's 3-D error (in the new unit) unchanged."""
    size = default.scenario.image_size
    world, image = default.calibration.view(0)
    extent = np.ptp(world, axis=0).max()
    offset = np.array([1.0, -2.0, 0.5]) * shift * extent
    moved = (world + offset) * scale
    e = np.asarray(size, dtype=float) / 2
    assert relative(project(fit_radial_alignment(moved, image, e).M, moved),
                    project(fit_radial_alignment(world, image, e).M, world)) <= 1e-9
    fit_a = fit_method("radial", default.calibration, image_size=size, orders=(3, 3, 3, 3))
    err_a = fit_a.reconstruct_points(default.test) - default.test.world
    pts = default.calibration.with_world((default.calibration.world + offset) * scale)
    test = default.test.with_world((default.test.world + offset) * scale)
    fit_b = fit_method("radial", pts, image_size=size, orders=(3, 3, 3, 3))
    err_b = (fit_b.reconstruct_points(test) - test.world) / scale
    assert np.abs(err_b - err_a).max() <= 1e-6 * np.abs(err_a).max()


def test_refusals_name_the_problem(default):
    world, image = default.calibration.view(0)
    e = np.asarray(default.scenario.image_size, dtype=float) / 2
    with pytest.raises(DegenerateConfigurationError, match=f"at least {MIN_RADIAL_POINTS} points"):
        fit_radial_alignment(world[:MIN_RADIAL_POINTS - 1], image[:MIN_RADIAL_POINTS - 1], e)
    face = np.isclose(world[:, 2], world[:, 2].min())
    assert face.sum() >= 20
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        fit_radial_alignment(world[face], image[face], e)
    # the reason, checked on the system itself: on one face (Z constant) the Z and constant columns of each
    # block are proportional, so (R1) has two exactly zero singular values besides its noisy solution's
    Xh = np.column_stack([world[face], np.ones(face.sum())])
    s = np.linalg.svd(alignment_system(Xh, (image[face] - e) / 1000.0), compute_uv=False)
    assert s[-2] <= 1e-12 * s[0] and s[-3] > 1e-6 * s[0]
    # every pixel on one line through e
    rng = np.random.default_rng(0)
    line = e + np.outer(rng.uniform(-500, 500, 40), [0.6, 0.8])
    with pytest.raises(DegenerateConfigurationError, match="one line through the centre of distortion"):
        fit_radial_alignment(world[::20][:40], line, e)
    with pytest.raises(InputError, match="first_step"):
        PaperOptions(first_step="tsai")
    with pytest.raises(InputError, match="distortion_centre"):
        PaperOptions(distortion_centre="middle")


def test_centre_estimated_where_the_data_determine_it(pinhole):
    world = pinhole.calibration.view(0)[0]
    truth = pinhole.left.M
    e_true = np.array([1400.0, 1150.0])
    guess = np.asarray(pinhole.scenario.image_size, dtype=float) / 2
    image = family_lens(project(truth, world), e_true, FAMILY)
    e, determined = estimate_centre(world, image, guess)
    assert determined and np.abs(e - e_true).max() < 1e-6
    # without a lens every centre satisfies (R1): a null space of dimension 3, so the guess is kept
    e, determined = estimate_centre(world, project(truth, world), guess)
    assert not determined and np.array_equal(e, guess)
    assert CENTRE_DETERMINED > 1


def test_saved_radial_camera_round_trips(default):
    size = default.scenario.image_size
    model = fit_method("radial", default.calibration, image_size=size, orders=(3, 3, 3, 3),
                       distortion_centre="estimate")
    for cam in model.cameras:
        back = camera_from_dict(cam.to_dict())
        assert isinstance(back, PaperCamera)
        assert back.first_step == "radial" and back.formulation == "normalized"
        assert np.array_equal(back.distortion_centre, cam.distortion_centre)
        assert np.array_equal(back.M, cam.M)
    bad = model.cameras[0].to_dict() | {"first_step": "tsai"}
    with pytest.raises(InputError, match="first_step"):
        camera_from_dict(bad)
    bad = model.cameras[0].to_dict() | {"distortion_centre": [1.0]}
    with pytest.raises(InputError, match="distortion_centre"):
        camera_from_dict(bad)
