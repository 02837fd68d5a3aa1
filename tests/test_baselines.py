"""Tsai's two-step calibration and the OpenCV reference (stereocal.baselines)."""

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stereocal.baselines import (OPENCV_STARTS, OpenCVCamera, TsaiCamera, fit_opencv_camera,
                                 fit_tsai_camera)
from stereocal.camera import Camera, Intrinsics, project
from stereocal.errors import DegenerateConfigurationError, InputError, StereocalError
from stereocal.linear import decompose_projection, fit_dlt
from stereocal.methods import RigModel, fit_method
from stereocal.scene import PAPER_IMAGE_SIZE, paper_rig

from helpers import camera_and_points, random_camera, world_cloud
from stereocal.reference import dlt_normalized

MYPTV_POINTS = Path(__file__).resolve().parents[1] / "data" / "real" / "myptv_example" / "points.csv"


def tsai_distort(ideal, center, kappa1, sx=1.0):
    """Distorted pixels of ideal ones, Tsai's model with unit pixel pitch, by bisection.

    Independent of the Newton iteration in :mod:`stereocal.baselines`: in sensor
    coordinates ``((u - cx) / sx, v - cy)``, solves ``s + kappa1 r_u^2 s^3 = 1`` for
    ``s = r_d / r_u`` on ``[0, 1.5]``, where the left side is increasing whenever
    a root exists.
    """
    to_sensor = np.array([1.0 / sx, 1.0])
    xu = (ideal - np.asarray(center)) * to_sensor
    c = kappa1 * np.sum(xu**2, axis=1)
    lo, hi = np.zeros_like(c), np.full_like(c, 1.5)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        above = mid + c * mid**3 > 1.0
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    return center + xu * (0.5 * (lo + hi))[:, None] / to_sensor


def tsai_truth(which: str):
    """A Tsai camera on a pose of the paper's rig, and its pinhole :class:`Camera`.

    ``"square"``: the left pose with square pixels (``sx = 1``); ``"paper"``: the
    right camera's printed intrinsics (``alpha_x != alpha_y``, so ``sx != 1``).
    Both have their true principal point away from the image centre and a
    kappa1 that moves the image corners by about 2.5 %.
    """
    left, right = paper_rig()
    if which == "square":
        pose, intr = left, Intrinsics(3500.0, 3500.0, left.intrinsics.cx, left.intrinsics.cy)
    else:
        pose, intr = right, right.intrinsics
    pinhole = Camera(intr, pose.R, pose.t, image_size=PAPER_IMAGE_SIZE)
    f = intr.fy
    truth = TsaiCamera(f=f, kappa1=0.2 / f**2, sx=intr.fx / intr.fy, R=pose.R, T=pose.t,
                       center=(intr.cx, intr.cy), image_size=PAPER_IMAGE_SIZE)
    return truth, pinhole


def assert_same_tsai(fit: TsaiCamera, truth: TsaiCamera, rtol: float) -> None:
    assert fit.f == pytest.approx(truth.f, rel=rtol)
    assert fit.kappa1 == pytest.approx(truth.kappa1, rel=rtol)
    assert fit.sx == pytest.approx(truth.sx, rel=rtol)
    np.testing.assert_allclose(fit.R, truth.R, atol=rtol)
    assert np.linalg.norm(fit.T - truth.T) <= rtol * np.linalg.norm(truth.T)


def rms(predicted, observed) -> float:
    """``sqrt(sum |predicted - observed|^2 / N)``: cv2.calibrateCamera's reprojection RMS."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(predicted) - observed) ** 2, axis=1))))


def assert_same_use(rebuilt, camera, world, pixels) -> None:
    """The rebuilt camera applies the calibration as the original does, to 1e-12 relative."""
    np.testing.assert_allclose(rebuilt.M, camera.M, rtol=1e-12, atol=0)
    np.testing.assert_allclose(rebuilt.correct(pixels), camera.correct(pixels), rtol=1e-12, atol=0)
    np.testing.assert_allclose(rebuilt.project(world), camera.project(world), rtol=1e-12, atol=0)


def json_round_trip(camera) -> dict:
    return json.loads(json.dumps(camera.to_dict()))


# ------------------------------------------------------------------------------ Tsai


@pytest.mark.parametrize("refine", ["standard", "full"])
@pytest.mark.parametrize("which", ["square", "paper"])
def test_tsai_recovers_truth_at_zero_noise(clean_data, which, refine):
    truth, pinhole = tsai_truth(which)
    world = clean_data.calibration.world
    observed = tsai_distort(pinhole.project(world, distort=False), truth.center, truth.kappa1,
                            truth.sx)
    fit = fit_tsai_camera(world, observed, image_size=PAPER_IMAGE_SIZE, center=truth.center,
                          refine=refine)
    assert_same_tsai(fit, truth, 1e-6)
    if which == "square":
        assert fit.sx == pytest.approx(1.0, abs=1e-9)
    assert fit.refine == refine
    assert fit.rms < 1e-6
    np.testing.assert_allclose(fit.M, pinhole.M, rtol=1e-6, atol=1e-6 * np.abs(pinhole.M).max())


@settings(max_examples=20, deadline=None)
@given(camera_and_points(n=40), st.floats(-0.2, 0.3))
def test_tsai_exact_on_random_cameras(rig, kappa):
    cam, world = rig
    f = cam.intrinsics.fy
    truth = TsaiCamera(f=f, kappa1=kappa / f**2, sx=cam.intrinsics.fx / f,
                       R=cam.R, T=cam.t, center=(cam.intrinsics.cx, cam.intrinsics.cy))
    fit = fit_tsai_camera(world, truth.project(world), image_size=cam.image_size, center=truth.center)
    assert_same_tsai(fit, truth, 1e-8)


def test_tsai_project_and_correct_round_trip(clean_data):
    truth, pinhole = tsai_truth("paper")
    world = clean_data.calibration.world
    ideal = pinhole.project(world, distort=False)
    observed = truth.project(world)
    # project inverts the lens as the independent bisection does ...
    np.testing.assert_allclose(observed, tsai_distort(ideal, truth.center, truth.kappa1, truth.sx), atol=1e-9)
    assert np.abs(observed - ideal).max() > 10.0  # ... and the lens is not a no-op
    # ... correct undoes it, and M is the ideal pinhole camera
    np.testing.assert_allclose(truth.correct(observed), ideal, atol=1e-9)
    np.testing.assert_allclose(project(truth.M, world), ideal, atol=1e-9)
    np.testing.assert_allclose(truth.project(world, distort=False), ideal, atol=1e-9)


def test_tsai_distortion_sign_follows_tsai(clean_data):
    """kappa1 > 0 pulls observed points toward the centre (barrel), OpenCV's k1 < 0."""
    truth, _ = tsai_truth("square")
    world = clean_data.calibration.world
    c = np.asarray(truth.center)
    r_observed = np.linalg.norm(truth.project(world) - c, axis=1)
    r_ideal = np.linalg.norm(truth.project(world, distort=False) - c, axis=1)
    assert np.all(r_observed <= r_ideal) and truth.kappa1 > 0


def test_tsai_default_center_is_half_the_image_size(clean_data):
    cam = fit_tsai_camera(clean_data.calibration.world, clean_data.calibration.left,
                          image_size=(3026, 2166))
    assert cam.center == (1513.0, 1083.0)
    # the default rig's barrel lens: kappa1 > 0, and a far better fit than the DLT's
    linear = project(fit_dlt(clean_data.calibration.world, clean_data.calibration.left),
                     clean_data.calibration.world) - clean_data.calibration.left
    assert cam.kappa1 > 0
    assert 0 < cam.rms < 0.5 * np.sqrt(np.mean(np.sum(linear**2, axis=1)))


def test_tsai_to_dict_is_json(clean_data):
    cam = fit_tsai_camera(clean_data.calibration.world, clean_data.calibration.left,
                          image_size=PAPER_IMAGE_SIZE)
    d = json.loads(json.dumps(cam.to_dict()))
    assert d["model"] == "tsai" and d["refine"] == "standard"
    np.testing.assert_array_equal(d["M"], cam.M)
    rebuilt = TsaiCamera(**{k: d[k] for k in ("f", "kappa1", "sx", "R", "T", "center",
                                              "pixel_size", "image_size")})
    np.testing.assert_allclose(rebuilt.M, cam.M)


@pytest.mark.parametrize("offset", [(45.0, -35.0), (-30.0, 50.0)])
def test_tsai_full_refines_the_principal_point(clean_data, offset):
    """A principal point 60 px from the image centre: the two-step method with the
    default centre is biased, the full refinement recovers the camera."""
    left, _ = paper_rig()
    W, H = PAPER_IMAGE_SIZE
    truth = TsaiCamera(f=3500.0, kappa1=0.2 / 3500.0**2, sx=1.0, R=left.R, T=left.t,
                       center=(W / 2 + offset[0], H / 2 + offset[1]), image_size=PAPER_IMAGE_SIZE)
    world = clean_data.calibration.world
    observed = truth.project(world)
    standard = fit_tsai_camera(world, observed, image_size=PAPER_IMAGE_SIZE)
    assert standard.center == (W / 2, H / 2)
    assert standard.rms > 0.3 and abs(standard.f - truth.f) > 10.0
    full = fit_tsai_camera(world, observed, image_size=PAPER_IMAGE_SIZE, refine="full")
    assert np.linalg.norm(np.subtract(full.center, truth.center)) < 0.1
    assert_same_tsai(full, truth, 1e-6)
    assert full.rms < 1e-6


@pytest.mark.parametrize("refine", ["standard", "full"])
def test_tsai_from_dict_round_trip(default_data, refine):
    d = default_data
    cam = fit_tsai_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                          refine=refine)
    rebuilt = TsaiCamera.from_dict(json_round_trip(cam))
    assert_same_use(rebuilt, cam, d.test.world, d.test.left)
    assert (rebuilt.refine, rebuilt.center, rebuilt.image_size, rebuilt.rms) == \
        (refine, cam.center, cam.image_size, cam.rms)


def test_tsai_from_dict_of_an_unfitted_camera():
    """No image size and a NaN rms (stored as null by stereocal.io.write_json)."""
    truth, _ = tsai_truth("paper")
    cam = TsaiCamera(f=truth.f, kappa1=truth.kappa1, sx=truth.sx, R=truth.R, T=truth.T, center=truth.center)
    fields = {**json_round_trip(cam), "rms": None}
    rebuilt = TsaiCamera.from_dict(fields)
    assert rebuilt.image_size == (0, 0) and math.isnan(rebuilt.rms)
    np.testing.assert_array_equal(rebuilt.M, cam.M)


@pytest.mark.parametrize("change, message", [
    ({"f": None}, "f: expected a number"),
    ({"kappa1": "0.1"}, "kappa1: expected a number"),
    ({"R": np.eye(2).tolist()}, "R: expected shape"),
    ({"R": (2 * np.eye(3)).tolist()}, "R: must be a proper rotation"),
    ({"center": [1.0]}, "center"),
    ({"pixel_size": [0.0, 1.0]}, "pixel_size: must be positive"),
    ({"image_size": [-1, 2]}, "image_size"),
    ({"refine": "fast"}, "refine"),
    ({"model": "opencv_full"}, "model: expected 'tsai'"),
    ({"M": np.eye(3, 4).tolist()}, "M: does not match"),
])
def test_tsai_from_dict_rejects_bad_fields(clean_data, change, message):
    cam = fit_tsai_camera(clean_data.calibration.world, clean_data.calibration.left,
                          image_size=PAPER_IMAGE_SIZE)
    with pytest.raises(InputError, match=message):
        TsaiCamera.from_dict({**json_round_trip(cam), **change})


def test_tsai_from_dict_names_missing_fields():
    truth, _ = tsai_truth("square")
    fields = truth.to_dict()
    del fields["kappa1"], fields["T"]
    with pytest.raises(InputError, match="kappa1, T: missing"):
        TsaiCamera.from_dict(fields)
    with pytest.raises(InputError, match="d: expected a dict"):
        TsaiCamera.from_dict([1, 2])


def test_tsai_refuses_coplanar_points(clean_data):
    world = clean_data.calibration.world
    face = world[:, 2] == 0
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        fit_tsai_camera(world[face], clean_data.calibration.left[face], image_size=PAPER_IMAGE_SIZE)


def test_tsai_refuses_too_few_points(clean_data):
    w, uv = clean_data.calibration.world[:6], clean_data.calibration.left[:6]
    with pytest.raises(DegenerateConfigurationError, match="at least 7"):
        fit_tsai_camera(w, uv, image_size=PAPER_IMAGE_SIZE)


def test_tsai_refuses_left_handed_world(clean_data):
    world = clean_data.calibration.world
    with pytest.raises(DegenerateConfigurationError, match="left-handed"):
        fit_tsai_camera(world * [-1.0, 1.0, 1.0], clean_data.calibration.left,
                        image_size=PAPER_IMAGE_SIZE)


@pytest.mark.parametrize("change, message", [
    ({"refine": "fast"}, "refine"),
    ({"image_size": (3026,)}, "image_size"),
    ({"image_size": (-1, 2166)}, "image_size"),
    ({"pixel_size": (0.0, 1.0)}, "pixel_size"),
    ({"center": (1.0, np.nan)}, "center"),
])
def test_tsai_rejects_bad_options(clean_data, change, message):
    options = {"image_size": PAPER_IMAGE_SIZE, **change}
    with pytest.raises(InputError, match=message):
        fit_tsai_camera(clean_data.calibration.world, clean_data.calibration.left, **options)


def test_tsai_rejects_bad_points(clean_data):
    world, uv = clean_data.calibration.world, clean_data.calibration.left.copy()
    uv[3, 1] = np.nan
    with pytest.raises(InputError, match="image.*NaN"):
        fit_tsai_camera(world, uv, image_size=PAPER_IMAGE_SIZE)
    with pytest.raises(InputError, match="same number of rows"):
        fit_tsai_camera(world[:-1], clean_data.calibration.left, image_size=PAPER_IMAGE_SIZE)
    with pytest.raises(InputError, match=r"world.*\(N, 3\)"):
        fit_tsai_camera(world[:, :2], clean_data.calibration.left, image_size=PAPER_IMAGE_SIZE)


# ---------------------------------------------------------------------------- OpenCV


def test_opencv_full_model_recovers_the_default_rig(clean_data):
    d = clean_data
    for cam, uv, test_uv in ((d.left, d.calibration.left, d.test.left),
                             (d.right, d.calibration.right, d.test.right)):
        fit = fit_opencv_camera(d.calibration.world, uv, image_size=d.scenario.image_size)
        # OpenCV rounds the points to float32 internally: ~5e-5 px of quantisation
        assert fit.rms < 1e-4
        np.testing.assert_allclose(fit.K, cam.K, rtol=1e-6, atol=1e-12)
        # k2 and k3 trade off against each other, so they are looser; the
        # pixel-level comparisons below check the lens as a whole
        dist_error = np.abs(fit.dist - cam.distortion.as_opencv())
        assert np.all(dist_error <= [1e-5, 2e-4, 1e-7, 1e-7, 1e-3]), dist_error
        np.testing.assert_allclose(fit.R, cam.R, atol=1e-6)
        np.testing.assert_allclose(fit.t, cam.t, atol=1e-3)
        np.testing.assert_allclose(fit.correct(test_uv), cam.undistort(test_uv), atol=2e-4)
        np.testing.assert_allclose(fit.project(d.test.world), test_uv, atol=2e-4)


def test_opencv_correct_matches_camera_undistort(clean_data):
    """With the true parameters, correct() is Camera.undistort (same lens convention)."""
    d = clean_data
    cam = OpenCVCamera(K=d.left.K, dist=d.left.distortion.as_opencv(), R=d.left.R, t=d.left.t,
                       rms=0.0, model="full", image_size=d.scenario.image_size)
    np.testing.assert_allclose(cam.correct(d.calibration.left), d.left.undistort(d.calibration.left),
                               atol=1e-6)
    np.testing.assert_allclose(cam.project(d.calibration.world), d.calibration.left, atol=1e-6)
    np.testing.assert_allclose(cam.M, d.left.M, rtol=1e-12)
    np.testing.assert_allclose(cam.as_camera().project(d.test.world), d.left.project(d.test.world))


def test_opencv_k1_model_frees_only_k1(clean_data):
    d = clean_data
    fit = fit_opencv_camera(d.calibration.world, d.calibration.left,
                            image_size=d.scenario.image_size, model="k1")
    assert fit.model == "k1"
    assert fit.dist[0] < 0 and np.all(fit.dist[1:] == 0)
    assert 0 < fit.rms < 1.0  # the default lens has k2 and tangential terms it cannot fit
    d_json = json.loads(json.dumps(fit.to_dict()))
    assert d_json["model"] == "opencv_k1" and d_json["distortion"]["k2"] == 0
    np.testing.assert_array_equal(d_json["M"], fit.M)


def test_opencv_rejects_bad_input(clean_data):
    d = clean_data
    with pytest.raises(StereocalError, match="model.*'rational'"):
        fit_opencv_camera(d.calibration.world, d.calibration.left,
                          image_size=d.scenario.image_size, model="rational")
    face = d.calibration.world[:, 0] == 0
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        fit_opencv_camera(d.calibration.world[face], d.calibration.left[face],
                          image_size=d.scenario.image_size)


def test_opencv_rms_is_calibrate_cameras(default_data):
    """The RMS compared across starts is the one cv2.calibrateCamera reports."""
    d = default_data
    world, uv = d.calibration.world, d.calibration.left
    K0 = decompose_projection(fit_dlt(world, uv), method="rq").K.copy()
    K0[0, 1] = 0.0  # OpenCV's K has no skew
    uv32 = uv.astype(np.float32)
    reported, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [world.reshape(-1, 1, 3).astype(np.float32)], [uv32.reshape(-1, 1, 2)], d.scenario.image_size,
        K0, np.zeros(5), flags=cv2.CALIB_USE_INTRINSIC_GUESS)
    cam = OpenCVCamera(K=K, dist=dist, R=cv2.Rodrigues(rvecs[0])[0], t=tvecs[0], rms=reported, model="full")
    assert rms(cam.project(world), uv32) == pytest.approx(reported, rel=1e-6)
    fit = fit_opencv_camera(world, uv, image_size=d.scenario.image_size)
    assert fit.rms == pytest.approx(rms(fit.project(world), uv), rel=1e-12)
    assert fit.rms <= rms(cam.project(world), uv) * (1 + 1e-9)


@pytest.mark.parametrize("model", ["full", "k1", "tilted"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_opencv_never_ends_above_the_dlt_on_a_pinhole(model, seed):
    """Zero distortion, no skew, 0.3 px noise: the DLT camera is (nearly) a point of
    every model, and the fit must not end above its RMS."""
    rng = np.random.default_rng(seed)
    cam = random_camera(rng, distortion_scale=0.0)
    world = world_cloud(rng, cam, 40)
    uv = cam.project(world) + rng.normal(scale=0.3, size=(len(world), 2))
    fit = fit_opencv_camera(world, uv, image_size=cam.image_size, model=model)
    assert abs(fit.dlt_skew_deg) < 0.1
    assert fit.dlt_rms == pytest.approx(rms(project(fit_dlt(world, uv), world), uv), rel=1e-12)
    assert fit.rms <= fit.dlt_rms
    assert fit.start in OPENCV_STARTS


@pytest.fixture(scope="module")
def myptv():
    """MyPTV's three cameras on the 406 target points all of them see."""
    if not MYPTV_POINTS.is_file():
        pytest.skip(f"{MYPTV_POINTS} is missing")
    table = np.genfromtxt(MYPTV_POINTS, delimiter=",", names=True)  # empty fields read as NaN
    seen = np.all([np.isfinite(table[name]) for name in table.dtype.names], axis=0)
    world = np.column_stack([table[c][seen] for c in "XYZ"])
    return world, [np.column_stack([table[f"u{i}"][seen], table[f"v{i}"][seen]]) for i in (1, 2, 3)]


@pytest.mark.parametrize("model", ["full", "tilted"])
@pytest.mark.parametrize("camera", [0, 1, 2])
def test_opencv_never_ends_above_the_dlt_on_myptv(myptv, camera, model):
    """A long focal length, a 12 mm deep target and a DLT skew of ~0.2 deg: calibrateCamera
    alone ended above the DLT on cameras 2 and 3 (its own extrinsics, a principal point
    outside the image refused as a guess)."""
    world, pixels = myptv
    uv = pixels[camera]
    fit = fit_opencv_camera(world, uv, image_size=(1280, 1024), model=model)
    K = decompose_projection(fit_dlt(world, uv), method="rq").K
    assert fit.dlt_skew_deg == pytest.approx(math.degrees(math.atan(K[0, 1] / K[0, 0])), rel=1e-12)
    # The same skew from the normalised DLT written out in stereocal.reference (H&Z Sec. 4.4) and the angle theta between
    # the image axes, cos(theta) = -(m1 x m3).(m2 x m3) / (|m1 x m3| |m2 x m3|) (H&Z eq. 6.10 gives
    # K[0, 1] = -alpha cot(theta), so atan(K[0, 1] / K[0, 0]) = theta - 90 deg); the two DLTs solve one
    # problem, so they agree to round-off amplified by its conditioning (1e-9 deg, measured 1e-13)
    M = dlt_normalized(world, uv)
    c1, c2 = np.cross(M[0, :3], M[2, :3]), np.cross(M[1, :3], M[2, :3])
    theta = math.degrees(math.acos(-(c1 @ c2) / (np.linalg.norm(c1) * np.linalg.norm(c2))))
    assert fit.dlt_skew_deg == pytest.approx(theta - 90.0, abs=1e-9)
    # The skew is what makes the test a test: at the image's half-height it shears u by
    # tan(skew) * 512 px (1.9 to 2.2 px on these cameras), more than the DLT's own residual
    # (0.22 to 0.51 px RMS), so a zero-skew camera cannot reach the DLT's RMS by being the DLT camera
    assert math.tan(math.radians(abs(fit.dlt_skew_deg))) * 1024 / 2 > fit.dlt_rms
    assert fit.rms <= fit.dlt_rms


@pytest.fixture(scope="module")
def tilted_truth():
    """The default rig's left camera and lens with a sensor tilted by 3 and -2 degrees."""
    from stereocal.scene import Scenario, generate

    d = generate(Scenario(noise_sigma=0.0))
    dist = np.zeros(14)
    dist[:5] = d.left.distortion.as_opencv()
    dist[12:] = np.radians([3.0, -2.0])
    truth = OpenCVCamera(K=d.left.K, dist=dist, R=d.left.R, t=d.left.t, rms=0.0, model="tilted",
                         image_size=d.scenario.image_size)
    return truth, d


def test_opencv_tilted_model_recovers_a_tilted_camera(tilted_truth):
    truth, d = tilted_truth
    world = d.calibration.world
    uv = cv2.projectPoints(world.reshape(-1, 1, 3), cv2.Rodrigues(truth.R)[0], truth.t, truth.K,
                           truth.dist)[0].reshape(-1, 2)
    fit = fit_opencv_camera(world, uv, image_size=truth.image_size, model="tilted")
    assert fit.model == "tilted" and fit.dist.shape == (14,)
    assert fit.rms < 1e-4
    np.testing.assert_allclose(fit.dist[12:], truth.dist[12:], atol=1e-3)
    np.testing.assert_array_equal(fit.dist[5:12], 0.0)
    np.testing.assert_allclose(fit.K, truth.K, rtol=1e-5)
    # the untilted full model cannot absorb the tilt
    assert fit_opencv_camera(world, uv, image_size=truth.image_size).rms > 100 * fit.rms


def test_opencv_tilted_camera_interface(tilted_truth):
    truth, d = tilted_truth
    observed = truth.project(d.test.world)
    # correct() undoes the tilt and the lens: what remains is the pinhole M
    np.testing.assert_allclose(truth.correct(observed), project(truth.M, d.test.world), atol=1e-6)
    fields = json_round_trip(truth)
    assert fields["model"] == "opencv_tilted" and fields["distortion"]["tauX"] == pytest.approx(math.radians(3))
    with pytest.raises(InputError, match="dist: as_camera needs the 5"):
        truth.as_camera()
    with pytest.raises(InputError, match=r"dist: expected shape \(14,\)"):
        OpenCVCamera(K=truth.K, dist=truth.dist[:5], R=truth.R, t=truth.t, rms=0.0, model="tilted")


@pytest.mark.parametrize("model", ["full", "k1", "tilted"])
def test_opencv_from_dict_round_trip(default_data, model):
    d = default_data
    cam = fit_opencv_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                            model=model)
    rebuilt = OpenCVCamera.from_dict(json_round_trip(cam))
    assert_same_use(rebuilt, cam, d.test.world, d.test.left)
    for name in ("model", "image_size", "start", "rms", "dlt_rms", "dlt_skew_deg"):
        assert getattr(rebuilt, name) == getattr(cam, name), name
    np.testing.assert_array_equal(rebuilt.dist, cam.dist)


@pytest.mark.parametrize("change, message", [
    ({"model": "opencv_rational"}, "model: expected one of"),
    ({"K": np.eye(3)[:2].tolist()}, "K: expected shape"),
    ({"t": [0.0, 1.0, np.inf]}, "t: contains NaN"),
    ({"R": (-np.eye(3)).tolist()}, "R: must be a proper rotation"),
    ({"distortion": {"k1": 0.1}}, "k2, p1, p2, k3: missing"),
    ({"distortion": [0.0] * 5}, "distortion: expected a dict"),
    ({"distortion": dict.fromkeys(("k1", "k2", "p1", "p2", "k3", "tauX"), 0.0)}, "unknown coefficient.*'tauX'"),
    ({"distortion": dict.fromkeys(("k1", "k2", "p1", "p2"), 0.0) | {"k3": "0"}}, "k3: expected a number"),
    ({"start": "lucky"}, "start: expected one of"),
    ({"dlt_rms": [1.0]}, "dlt_rms: expected a number"),
    ({"M": np.eye(3, 4).tolist()}, "M: does not match"),
])
def test_opencv_from_dict_rejects_bad_fields(clean_data, change, message):
    d = clean_data
    cam = fit_opencv_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                            model="k1")
    with pytest.raises(InputError, match=message):
        OpenCVCamera.from_dict({**json_round_trip(cam), **change})


def test_opencv_from_dict_of_a_tilted_dict_without_tau(tilted_truth):
    fields = json_round_trip(tilted_truth[0])
    del fields["distortion"]["tauY"]
    with pytest.raises(InputError, match="tauY: missing"):
        OpenCVCamera.from_dict(fields)


# ------------------------------------------------- stereo reconstruction through methods


def _finite_reconstruction(model: RigModel, data) -> np.ndarray:
    X = model.reconstruct_points(data.test)
    assert X.shape == (len(data.test), 3) and np.all(np.isfinite(X))
    return np.linalg.norm(model.reconstruct_points(data.test_true) - data.test.world, axis=1).mean()


@pytest.mark.parametrize("name", ["tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted"])
def test_fit_method_reconstructs(default_data, name, capsys):
    d = default_data
    model = fit_method(name, d.calibration, image_size=d.scenario.image_size)
    assert model.name == name and not model.notes
    error = _finite_reconstruction(model, d)
    linear = fit_method("linear", d.calibration, image_size=d.scenario.image_size)
    # calibration error alone (noise-free test pixels): far below the linear model's
    assert error < 0.5 * _finite_reconstruction(linear, d)
    json.dumps(model.to_dict())
    assert capsys.readouterr() == ("", "")
