"""The openptv method and OpenPTV's camera files, checked against OpenPTV's own code (optv 0.3.2).

Expected values come from liboptv itself (``image_coordinates``, ``Calibration.from_file``,
``ControlParams.read_control_par``, ``point_positions``), from the model's formulas written out
here independently, or from round trips; the peer's traps are measured, the dangerous ones in a
child process only.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

from stereocal.camera import project as project_pinhole
from stereocal.cli import main
from stereocal.errors import DataFileError, DegenerateConfigurationError, InputError
from stereocal.io import write_points_csv
from stereocal.methods import LinearCamera, MirroredCamera, RigModel, camera_from_dict, fit_method
from stereocal.openptv import (AIR, Media, OpenPTVCamera, camera_from_projection, fit_openptv_camera,
                               openptv_from_model, read_openptv, read_ptv_par, write_openptv, write_ptv_par)
from stereocal.openptv.model import undistort_sensor
from stereocal.points import MultiViewPoints

# optv is pinned in environment.txt: these tests run (never skip) in make test and CI
import optv.calibration as optv_calibration  # noqa: E402
from optv.imgcoord import image_coordinates  # noqa: E402
from optv.parameters import ControlParams  # noqa: E402
from optv.transforms import (convert_arr_metric_to_pixel, correct_arr_brown_affine,  # noqa: E402
                             distort_arr_brown_affine, distorted_to_flat)

SIZE = (1280, 1024)
PIX = 0.01
#: A camera with every term of the model non-zero (k3 aside), about 1.5 m above the target.
TRUE = dict(position=(100.0, -200.0, 1500.0), angles=(0.15, -0.1, 0.2), cc=16.0, xh=0.12, yh=-0.08,
            radial=(-3e-4, 2e-7, 0.0), decentering=(2e-5, -1e-5), scale=1.002, shear=0.003, glass=(0.0, 0.0, 1.0))


def optv_cal(d: dict):
    """liboptv's Calibration of the parameters ``d``, built directly (not through OpenPTVCamera)."""
    return optv_calibration.Calibration(pos=np.array(d["position"]), angs=np.array(d["angles"]),
                                        prim_point=np.array([d["xh"], d["yh"], d["cc"]]),
                                        rad_dist=np.array(d["radial"]), decent=np.array(d["decentering"]),
                                        affine=np.array([d["scale"], d["shear"]]), glass=np.array(d["glass"]))


def air_cpar(n_cams=1, size=SIZE, pix=(PIX, PIX)):
    return ControlParams(n_cams, image_size=size, pixel_size=pix, cam_side_n=1.0, wall_ns=[1.0], wall_thicks=[0.0],
                         object_side_n=1.0)


def optv_pixels(d: dict, world, cpar=None):
    """OpenPTV's own projection, in OpenPTV's pixel convention (top-left pixel's centre at (0.5, 0.5))."""
    cpar = cpar or air_cpar()
    return convert_arr_metric_to_pixel(image_coordinates(world, optv_cal(d), cpar.get_multimedia_params()), cpar)


def target(spread=300.0, step=60.0, depths=(-150.0, -50.0, 50.0, 150.0)):
    x = np.arange(-spread, spread + 1, step)
    return np.array([(a, b, z) for a in x for b in x for z in depths])


@pytest.fixture(scope="module")
def views():
    """A target seen by TRUE (points inside its image), in the study's pixels."""
    world = target()
    uv = optv_pixels(TRUE, world) - 0.5
    inside = ((uv > 0) & (uv < np.subtract(SIZE, 1))).all(axis=1)
    return world[inside], uv[inside]


def camera(**changes) -> OpenPTVCamera:
    return OpenPTVCamera(**{**TRUE, **changes}, image_size=SIZE, pixel_size=(PIX, PIX))


# ---- the model ---------------------------------------------------------------------------------

def _model_by_hand(d, world):
    """The model of stereocal.openptv.model written out from liboptv's sources (imgcoord.c, trafo.c)."""
    o, p, k = d["angles"]
    Rx = np.array([[1, 0, 0], [0, np.cos(o), -np.sin(o)], [0, np.sin(o), np.cos(o)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(k), -np.sin(k), 0], [np.sin(k), np.cos(k), 0], [0, 0, 1]])
    Xc = (world - d["position"]) @ (Rx @ Ry @ Rz)
    x = -d["cc"] * Xc[:, 0] / Xc[:, 2] + d["xh"]
    y = -d["cc"] * Xc[:, 1] / Xc[:, 2] + d["yh"]
    (k1, k2, k3), (p1, p2), s, h = d["radial"], d["decentering"], d["scale"], d["shear"]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + p1 * (r2 + 2 * x * x) + 2 * p2 * x * y
    yd = y * radial + p2 * (r2 + 2 * y * y) + 2 * p1 * x * y
    x1, y1 = s * (xd - np.sin(h) * yd), s * np.cos(h) * yd  # 0.3.2: the scale multiplies both axes
    return np.column_stack([x1 / PIX + SIZE[0] / 2, SIZE[1] / 2 - y1 / PIX])


def test_projection_is_liboptvs_and_its_formula(views):
    world, uv = views
    assert np.abs(camera().project(world) - uv).max() < 1e-9
    assert np.abs(_model_by_hand(TRUE, world) - 0.5 - uv).max() < 1e-9


def test_pixel_convention_is_converted():
    """A point on the axis of a centred camera lands at OpenPTV's W/2, H/2: the study's (W-1)/2, (H-1)/2."""
    d = {**TRUE, "angles": (0.0, 0.0, 0.0), "xh": 0.0, "yh": 0.0, "radial": (0.0,) * 3, "decentering": (0.0, 0.0),
         "scale": 1.0, "shear": 0.0}
    on_axis = np.array([[100.0, -200.0, 0.0]])
    assert np.allclose(optv_pixels(d, on_axis), [[640.0, 512.0]], atol=1e-9)
    cam = OpenPTVCamera(**d, image_size=SIZE, pixel_size=(PIX, PIX))
    assert np.allclose(cam.project(on_axis), [[639.5, 511.5]], atol=1e-9)
    assert np.allclose(cam.K[:2, 2], [639.5, 511.5])


def test_M_and_correct_are_the_ideal_pinhole(views):
    world, uv = views
    cam = camera()
    assert np.abs(cam.correct(uv) - project_pinhole(cam.M, world)).max() < 1e-8
    # without lens terms correct() is the identity and M is the whole camera
    plain = camera(radial=(0.0,) * 3, decentering=(0.0, 0.0))
    assert np.abs(plain.correct(uv) - uv).max() < 1e-9
    assert np.abs(project_pinhole(plain.M, world) - plain.project(world)).max() < 1e-9


def test_exact_inverse_against_liboptvs():
    rng = np.random.default_rng(3)
    sensor = rng.uniform(-6, 6, (200, 2))
    cal = optv_cal(TRUE)
    observed = distort_arr_brown_affine(sensor, cal)
    mine = undistort_sensor(observed, TRUE["radial"], TRUE["decentering"], TRUE["scale"], TRUE["shear"])
    assert np.abs(mine - sensor).max() < 1e-12
    assert np.abs(correct_arr_brown_affine(observed, cal) - sensor).max() < 1e-6  # liboptv's, stops at 1e-8 rel.
    # the trap: liboptv's distorted_to_flat inverts the older affine step, off by |scx - 1| r here
    assert np.abs(distorted_to_flat(observed, cal) - (sensor - [TRUE["xh"], TRUE["yh"]])).max() > 5e-3


def test_scale_is_redundant_in_optv_032(views):
    world, _ = views
    cam = camera()
    canonical = cam.canonical()
    assert canonical.scale == 1.0 and canonical.cc != cam.cc
    assert np.abs(canonical.project(world) - cam.project(world)).max() < 1e-9


def test_defaults_of_liboptv_are_not_air():
    """Measured: a default Calibration's zero glass vector projects NaN; a default ControlParams (no wall,
    n2 = 0) projects as air but gives NaN rays in point_positions."""
    world = target()[:3]
    zero_glass = image_coordinates(world, optv_cal({**TRUE, "glass": (0.0, 0.0, 0.0)}),
                                   air_cpar().get_multimedia_params())
    assert np.isnan(zero_glass).all()
    with pytest.raises(InputError, match="glass"):
        camera(glass=(0.0, 0.0, 0.0))
    from optv.orientation import point_positions
    from optv.parameters import VolumeParams

    cams, world, pixels = _rig()
    seen = np.isfinite(pixels[0]).all(axis=1) & np.isfinite(pixels[1]).all(axis=1)
    flat = np.stack([c.flat(p[seen]) for c, p in zip(cams, pixels)], axis=1)
    cals = [optv_cal({**TRUE, "position": c.position, "angles": c.angles}) for c in cams]
    assert np.isnan(point_positions(flat, ControlParams(2), cals, VolumeParams())[0]).all()
    assert np.abs(point_positions(flat, air_cpar(2), cals, VolumeParams())[0] - world[seen]).max() < 1e-8


# ---- the fit -----------------------------------------------------------------------------------

def test_recovers_the_camera_exactly(views):
    world, uv = views
    fitted = fit_openptv_camera(world, uv, image_size=SIZE)
    assert fitted.rms < 1e-6
    truth = camera().canonical()
    for name in ("position", "angles", "cc", "xh", "yh", "decentering", "shear"):
        assert np.allclose(getattr(fitted, name), getattr(truth, name), rtol=1e-6, atol=1e-9), name
    assert np.allclose(fitted.radial[:2], truth.radial[:2], rtol=1e-6) and abs(fitted.radial[2]) < 1e-12


def test_noise_floor(views):
    world, uv = views
    rng = np.random.default_rng(7)
    noisy = uv + rng.normal(0.0, 0.2, uv.shape)
    fitted = fit_openptv_camera(world, noisy, image_size=SIZE)
    true_rms = np.sqrt(np.mean(np.sum((uv - noisy) ** 2, axis=1)))
    # least squares ends at or below the truth, and no lower than the 15 fitted dimensions allow
    assert np.sqrt(1 - 15 / noisy.size) * true_rms * 0.95 < fitted.rms <= true_rms
    assert np.abs(fitted.project(world) - uv).max() < 0.2


def test_analytic_jacobian_is_the_slope_of_liboptvs_residuals(views):
    """The fit's search direction (the model's formulas differentiated by hand) against central
    differences of liboptv's own residuals, at the start and at a camera with every lens term,
    the shear and the pixel height away from it."""
    from stereocal.linear import fit_dlt
    from stereocal.openptv.fit import _Problem

    world, uv = views
    start = camera_from_projection(fit_dlt(world, uv), image_size=SIZE, pixel_size=PIX)
    problem = _Problem(start, world, uv)
    x0 = problem.x0()
    moved = x0 + np.r_[1e-3, -2e-3, 1.5e-3, 2.0, -3.0, 5.0, 0.05, 0.01, -0.01, 0.004, -0.02, 0.01, 0.003, 1e-3,
                       -2e-3, 0.02]
    for x in (x0, moved):
        J = problem.jacobian(x)
        numeric = np.empty_like(J)
        for k in range(x.size):
            h = 1e-6 * max(1.0, abs(x[k]))
            up, down = x.copy(), x.copy()
            up[k] += h
            down[k] -= h
            numeric[:, k] = (problem.residuals(up) - problem.residuals(down)) / (2 * h)
        scale = np.abs(numeric).max(axis=0)
        assert (scale > 0).all()
        assert (np.abs(J - numeric).max(axis=0) < 1e-6 * scale).all()


def test_pixel_aspect_is_fitted_when_asked(views):
    world, _ = views
    stretched = OpenPTVCamera(**TRUE, image_size=SIZE, pixel_size=(PIX, PIX * 1.05))
    uv = stretched.project(world)
    assert fit_openptv_camera(world, uv, image_size=SIZE).rms > 0.5  # optv 0.3.2 has no aspect ratio
    fitted = fit_openptv_camera(world, uv, image_size=SIZE, fit_pixel_aspect=True)
    assert fitted.rms < 1e-6 and fitted.pixel_size[1] == pytest.approx(PIX * 1.05, rel=1e-8)


def test_left_handed_world_is_mirrored_and_reconstructed():
    rig, world, pixels = _rig()
    flipped = world * [1.0, 1.0, -1.0]
    model = fit_method("openptv", MultiViewPoints(flipped, *pixels), image_size=SIZE)
    assert all(isinstance(c, MirroredCamera) for c in model.cameras) and model.notes
    assert np.abs(model.reconstruct(*pixels) - flipped).max() < 1e-6
    with pytest.raises(InputError, match="mirrored"):
        openptv_from_model(model.cameras[0], image_size=SIZE, pixel_size=PIX, world_box=[[-1, -1, -1], [1, 1, 1]])
    linear = fit_method("linear", MultiViewPoints(flipped, *pixels), image_size=SIZE).cameras[0]
    box = [flipped.min(axis=0), flipped.max(axis=0)]
    with pytest.raises(InputError, match="left-handed"):
        openptv_from_model(linear, image_size=SIZE, pixel_size=PIX, world_box=box)


def test_never_calls_liboptvs_orientation(monkeypatch, views):
    import optv.orientation

    def refuse(*args, **kwargs):
        raise AssertionError("liboptv's orientation was called")

    monkeypatch.setattr(optv.orientation, "external_calibration", refuse)
    monkeypatch.setattr(optv.orientation, "full_calibration", refuse)
    world, uv = views
    fit_openptv_camera(world, uv, image_size=SIZE)
    rig, world, pixels = _rig()
    fit_method("openptv", MultiViewPoints(world, *pixels), image_size=SIZE).reconstruct(*pixels)


def test_external_calibration_with_six_points_kills_the_process():
    """The trap measured, in a child process: liboptv's raw_orient overruns its buffers."""
    code = textwrap.dedent("""
        import numpy as np
        from optv.calibration import Calibration
        from optv.parameters import ControlParams
        from optv.orientation import external_calibration
        cp = ControlParams(1, image_size=(1280, 1024), pixel_size=(0.01, 0.01), cam_side_n=1.0, wall_ns=[1.0],
                           wall_thicks=[0.0], object_side_n=1.0)
        cal = Calibration(pos=np.array([0.0, 0.0, 500.0]), prim_point=np.array([0.0, 0.0, 12.0]),
                          glass=np.array([0.0, 0.0, 1.0]))
        external_calibration(cal, np.random.default_rng(0).uniform(-50, 50, (6, 3)), np.full((6, 2), 600.0), cp)
        print("survived")
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and "survived" not in run.stdout


def test_full_calibrations_orient_moves_away_from_the_truth():
    """The peer's limit, measured: from the true camera with k1 = -1e-4, liboptv's orient() (exterior
    only) ends 0.06 px RMS and 0.24 mm away, and fails once k1 is freed."""
    from optv.orientation import full_calibration
    from optv.tracking_framebuf import TargetArray

    truth = {**TRUE, "radial": (-1e-4, 0.0, 0.0), "decentering": (0.0, 0.0), "scale": 1.0, "shear": 0.0,
             "position": (10.0, -20.0, 500.0), "angles": (0.05, -0.1, 0.2), "cc": 12.0, "xh": 0.1, "yh": -0.05}
    world = np.mgrid[-40:41:10, -40:41:10, -20:21:20].reshape(3, -1).T.astype(float)
    px = optv_pixels(truth, world)
    targets = TargetArray(len(world))
    for i, (t, p) in enumerate(zip(targets, px)):
        t.set_pos(p)
        t.set_pnr(i)
        t.set_sum_grey_value(10)
        t.set_pixel_counts(4, 2, 2)
        t.set_tnr(-1)
    cal = optv_cal(truth)
    full_calibration(cal, world, targets, air_cpar(), [])
    moved = convert_arr_metric_to_pixel(image_coordinates(world, cal, air_cpar().get_multimedia_params()), air_cpar())
    assert 0.03 < np.sqrt(np.mean(np.sum((moved - px) ** 2, axis=1))) < 0.1
    assert np.abs(cal.get_pos() - truth["position"]).max() > 0.1
    with pytest.raises(ValueError, match="Orientation iteration failed"):
        full_calibration(optv_cal(truth), world, targets, air_cpar(), ["k1"])


# ---- a rig -------------------------------------------------------------------------------------

def _rig(media=AIR, three=False):
    """Two (or three) exact OpenPTV cameras about a target, and their study pixels (NaN outside the image)."""
    poses = [((300.0, -100.0, 1500.0), (0.07, 0.2, 0.1)), ((-300.0, 100.0, 1500.0), (-0.07, -0.2, -0.1)),
             ((0.0, 400.0, 1400.0), (-0.28, 0.0, 0.05))][: 3 if three else 2]
    glass = media.glass or (0.0, 0.0, 1.0)
    cams = [OpenPTVCamera(**{**TRUE, "position": p, "angles": a, "glass": glass}, image_size=SIZE,
                          pixel_size=(PIX, PIX), media=media) for p, a in poses]
    world = target(200.0, 50.0, (-150.0, -50.0, 50.0, 150.0))
    pixels = []
    for cam in cams:
        uv = cam.project(world)
        uv[~((uv > 0) & (uv < np.subtract(SIZE, 1))).all(axis=1)] = np.nan
        pixels.append(uv)
    keep = np.sum([np.isfinite(p[:, 0]) for p in pixels], axis=0) >= 2
    return cams, world[keep], [p[keep] for p in pixels]


def test_point_positions_reconstructs_exactly_and_as_eq9():
    cams, world, pixels = _rig(three=True)
    pixels[2][::3] = np.nan  # some points are seen by two cameras only
    model = RigModel("openptv", tuple(cams))
    X = model.reconstruct(*pixels)
    assert np.abs(X - world).max() < 1e-8
    from stereocal.triangulation import triangulate

    linear = triangulate([c.M for c in cams], [np.where(np.isnan(p), np.nan, c.correct(np.nan_to_num(p)))
                                               for c, p in zip(cams, pixels)])
    assert np.abs(X - linear).max() < 1e-8
    one = [pixels[0][:3], np.full((3, 2), np.nan), np.full((3, 2), np.nan)]
    assert np.isnan(model.reconstruct(*one)).all()


def test_multimedia_fit_and_reconstruction():
    water = Media(n1=1.0, n2=(1.49,), d=(5.0,), n3=1.33, glass=(0.0, 0.0, 300.0))
    cams, world, pixels = _rig(water)
    X = RigModel("openptv", tuple(cams)).reconstruct(*pixels)
    assert np.abs(X - world).max() < 1e-3  # liboptv's multimedia iteration stops at 1e-3 mm
    seen = np.isfinite(pixels[0]).all(axis=1)
    fitted = fit_openptv_camera(world[seen], pixels[0][seen], image_size=SIZE, media=water)
    assert fitted.rms < 1e-6 and fitted.media == water
    assert fit_openptv_camera(world[seen], pixels[0][seen], image_size=SIZE).rms > 0.1  # air is not water
    with pytest.raises(InputError, match="glass"):
        Media(n1=1.0, n2=(1.49,), d=(5.0,), n3=1.33)
    with pytest.raises(InputError, match="n2"):
        Media(n2=(0.5,))


def test_nominal_pixel_size_does_not_change_the_3d_error():
    cams, world, pixels = _rig()
    rng = np.random.default_rng(11)
    noisy = [p + rng.normal(0.0, 0.3, p.shape) for p in pixels]
    train = MultiViewPoints(world[::2], *[p[::2] for p in noisy])
    errors = []
    for pixel_size in (0.01, 0.0037):
        model = fit_method("openptv", train, image_size=SIZE, pixel_size=pixel_size)
        errors.append(np.nanmean(np.linalg.norm(model.reconstruct(*[p[1::2] for p in noisy]) - world[1::2], axis=1)))
    assert errors[0] > 0.01
    assert abs(errors[1] / errors[0] - 1) < 1e-4


# ---- JSON --------------------------------------------------------------------------------------

def test_to_dict_round_trip(views):
    world, _ = views
    cam = OpenPTVCamera(**TRUE, image_size=SIZE, pixel_size=(PIX, PIX * 1.01), rms=0.25,
                        media=Media(n2=(1.49,), n3=1.33, d=(5.0,), glass=(0.0, 0.0, 300.0)))
    back = camera_from_dict(json.loads(json.dumps(cam.to_dict())))
    assert isinstance(back, OpenPTVCamera) and back.to_dict() == cam.to_dict()
    assert np.abs(back.project(world) - cam.project(world)).max() == 0.0


@pytest.mark.parametrize("change, field", [
    ({"k1": None}, "k1"), ({"cc": float("nan")}, "cc"), ({"position": [1.0, 2.0]}, "position"),
    ({"pixel_size": [0.01, -0.01]}, "pixel_size"), ({"angles": "abc"}, "angles"), ({"scale": 0.0}, "scale"),
    ({"media": {"n1": 0.5}}, "n1"), ({"image_size": [0, 10]}, "image_size"), ({"shear": True}, "shear"),
])
def test_from_dict_names_the_bad_field(change, field):
    d = camera().to_dict()
    d.pop("M")
    d.update(change)
    if change.get("k1", 0) is None:
        del d["k1"]
    with pytest.raises(InputError, match=field) as info:
        camera_from_dict(d)
    assert "\n" not in str(info.value)


def test_from_dict_refuses_an_edited_M():
    d = camera().to_dict()
    d["cc"] = 16.5
    with pytest.raises(InputError, match="M: does not match"):
        OpenPTVCamera.from_dict(d)


# ---- files -------------------------------------------------------------------------------------

def test_files_round_trip_through_liboptvs_reader(tmp_path, views):
    world, _ = views
    cam = camera(radial=(-3e-4, 2e-7, 3e-9))
    write_openptv(cam, tmp_path / "cam1.ori", tmp_path / "cam1.addpar")
    cal = optv_calibration.Calibration()
    cal.from_file(str(tmp_path / "cam1.ori"), str(tmp_path / "cam1.addpar"))
    theirs = convert_arr_metric_to_pixel(image_coordinates(world, cal, air_cpar().get_multimedia_params()),
                                         air_cpar()) - 0.5
    assert np.abs(theirs - cam.project(world)).max() < 1e-9  # the stated precision is 0.05 px
    back = read_openptv(tmp_path / "cam1.ori", tmp_path / "cam1.addpar", image_size=SIZE, pixel_size=PIX)
    assert back.to_dict() == cam.to_dict()


def test_reads_what_liboptv_writes(tmp_path, views):
    world, _ = views
    cal = optv_cal(TRUE)
    cal.write(str(tmp_path / "c.ori").encode(), str(tmp_path / "c.addpar").encode())
    cam = read_openptv(tmp_path / "c.ori", tmp_path / "c.addpar", image_size=SIZE, pixel_size=PIX)
    back = optv_calibration.Calibration()
    back.from_file(str(tmp_path / "c.ori"), str(tmp_path / "c.addpar"))
    assert np.allclose(cam.position, back.get_pos(), rtol=0, atol=0) and cam.cc == back.get_primary_point()[2]
    theirs = convert_arr_metric_to_pixel(image_coordinates(world, back, air_cpar().get_multimedia_params()),
                                         air_cpar()) - 0.5
    assert np.abs(theirs - cam.project(world)).max() < 1e-9
    no_addpar = read_openptv(tmp_path / "c.ori", None, image_size=SIZE, pixel_size=PIX)
    assert no_addpar.radial == (0.0, 0.0, 0.0) and no_addpar.scale == 1.0


def test_ptv_par_is_read_by_liboptv(tmp_path):
    water = Media(n1=1.0, n2=(1.49,), d=(5.0,), n3=1.33, glass=(0.0, 0.0, 300.0))
    write_ptv_par(tmp_path / "ptv.par", [SIZE, SIZE, SIZE], (0.0123, 0.0124), water)
    cpar = ControlParams(3)
    cpar.read_control_par(str(tmp_path / "ptv.par"))
    mm = cpar.get_multimedia_params()
    assert cpar.get_num_cams() == 3 and tuple(cpar.get_image_size()) == SIZE
    assert tuple(cpar.get_pixel_size()) == (0.0123, 0.0124)
    assert (mm.get_n1(), mm.get_n2()[0], mm.get_n3(), mm.get_d()[0]) == (1.0, 1.49, 1.33, 5.0)
    back = read_ptv_par(tmp_path / "ptv.par")
    assert back["image_size"] == SIZE and back["pixel_size"] == (0.0123, 0.0124) and back["n_cameras"] == 3
    assert back["media"].n2 == (1.49,) and back["calibration_names"] == ["cal/cam1.tif", "cal/cam2.tif", "cal/cam3.tif"]
    with pytest.raises(InputError, match="one image size"):
        write_ptv_par(tmp_path / "x.par", [SIZE, (640, 480)], PIX)


def _ori_lines(tmp_path):
    write_openptv(camera(), tmp_path / "good.ori", tmp_path / "good.addpar")
    return (tmp_path / "good.ori").read_text().splitlines(), (tmp_path / "good.addpar").read_text()


@pytest.mark.parametrize("edit, where", [
    (lambda lines: lines[:-1], "line 9: the file ends after 18 of its 21 numbers; missing the glass vector"),
    # a line gone: named where liboptv's layout first breaks
    (lambda lines: lines[:1] + lines[2:], "line 7: the file ends after 18 of its 21 numbers"),
    (lambda lines: [lines[0].replace("100", "nan", 1)] + lines[1:], "line 1: projection centre (x0 y0 z0) is not "
                                                                     "finite"),
    (lambda lines: lines + ["7"], "line 12: 22 numbers, more than the file's 21"),
    (lambda lines: [lines[0] + " 5"] + lines[1:], "line 1: 22 numbers"),
    (lambda lines: [lines[0].replace("100", "1O0", 1)] + lines[1:], "line 1: expected a number, got '1O0'"),
    (lambda lines: lines[:3] + ["    1 0 0", "    0 1 0", "    0 1 1"] + lines[6:], "lines 4-6: the rotation matrix "
                                                                                     "is not a rotation"),
    (lambda lines: lines[:3] + ["    1 0 0", "    0 1 0", "    0 0 1"] + lines[6:],
     "lines 4-6: the rotation matrix differs from the one of the angles"),
    (lambda lines: lines[:8] + ["    -16"] + lines[9:], "line 9: the principal distance"),
    (lambda lines: lines[:10] + ["    0 0 0"], "line 11: the glass vector is zero"),
])
def test_malformed_ori_names_file_and_line(tmp_path, edit, where):
    lines, _ = _ori_lines(tmp_path)
    bad = tmp_path / "bad.ori"
    bad.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(DataFileError) as info:
        read_openptv(bad, tmp_path / "good.addpar", image_size=SIZE, pixel_size=PIX)
    message = str(info.value)
    assert message.startswith(f"{bad}, line") and where in message and "\n" not in message


@pytest.mark.parametrize("text, where", [
    ("1e-4 0 0 0 0 1", "line 1: the file ends after 6 of its 7 numbers; missing the she"),
    ("1e-4 0 0 nan 0 1 0", "line 1: p1 is not finite"),
    ("1e-4 0 0 0 0 1 0 0", "line 1: 8 numbers, more than the file's 7"),
    ("1e-4 0 0 0 0\n-1 0", "line 2: expected scx > 0"),
])
def test_malformed_addpar_names_file_and_line(tmp_path, text, where):
    _ori_lines(tmp_path)
    bad = tmp_path / "bad.addpar"
    bad.write_text(text + "\n")
    with pytest.raises(DataFileError) as info:
        read_openptv(tmp_path / "good.ori", bad, image_size=SIZE, pixel_size=PIX)
    assert str(info.value).startswith(f"{bad}, line") and where in str(info.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(DataFileError, match="nothere.ori: file not found"):
        read_openptv(tmp_path / "nothere.ori", None, image_size=SIZE, pixel_size=PIX)


# ---- from other methods ------------------------------------------------------------------------

def test_a_linear_camera_with_openptvs_aspect_is_held_exactly(tmp_path, views):
    world, _ = views
    plain = camera(radial=(0.0,) * 3, decentering=(0.0, 0.0))
    linear = LinearCamera(plain.M * 3.7)
    box = [world.min(axis=0), world.max(axis=0)]
    held, deviation = openptv_from_model(linear, image_size=SIZE, pixel_size=PIX, world_box=box)
    assert deviation < 1e-6
    assert np.allclose(camera_from_projection(linear.M, image_size=SIZE).cc, plain.canonical().cc, rtol=1e-10)
    write_openptv(held, tmp_path / "c.ori", tmp_path / "c.addpar")
    cal = optv_calibration.Calibration()
    cal.from_file(str(tmp_path / "c.ori"), str(tmp_path / "c.addpar"))
    theirs = convert_arr_metric_to_pixel(image_coordinates(world, cal, air_cpar().get_multimedia_params()),
                                         air_cpar()) - 0.5
    assert np.abs(theirs - linear.project(world)).max() < 0.05


def test_other_cameras_are_fitted_over_the_volume_with_their_deviation(views):
    world, uv = views
    box = [world.min(axis=0), world.max(axis=0)]
    skewed = LinearCamera(np.diag([1.0, 1.03, 1.0]) @ camera(radial=(0.0,) * 3, decentering=(0.0, 0.0)).M)
    held, deviation = openptv_from_model(skewed, image_size=SIZE, pixel_size=PIX, world_box=box)
    grid = np.stack(np.meshgrid(*[np.linspace(a, b, 5) for a, b in zip(*box)], indexing="ij"), -1).reshape(-1, 3)
    assert 1.0 < deviation  # an aspect of 1.03 is not OpenPTV's
    assert np.linalg.norm(held.project(grid) - skewed.project(grid), axis=1).max() <= deviation + 1e-9
    opencv = fit_method("opencv", MultiViewPoints(world, uv), image_size=SIZE).cameras[0]
    held, deviation = openptv_from_model(opencv, image_size=SIZE, pixel_size=PIX, world_box=box)
    assert deviation < 0.25 and isinstance(held, OpenPTVCamera)  # distortion about the principal point, not xh
    with pytest.raises(InputError, match="world_box"):
        openptv_from_model(opencv, image_size=SIZE, pixel_size=PIX, world_box=[[1e6, 0, 0], [2e6, 1, 1]])


# ---- the command line --------------------------------------------------------------------------

def test_calibrate_and_reconstruct_with_openptv(tmp_path, capsys):
    cams, world, pixels = _rig()
    rng = np.random.default_rng(5)
    seen = np.isfinite(pixels[0]).all(axis=1) & np.isfinite(pixels[1]).all(axis=1)
    points = MultiViewPoints(world[seen], *[p[seen] + rng.normal(0, 0.1, p[seen].shape) for p in pixels])
    csv, out = tmp_path / "points.csv", tmp_path / "cal.json"
    write_points_csv(csv, points)
    code = main(["calibrate", str(csv), "--image-size", *map(str, SIZE), "--methods", "linear,openptv",
                 "--json", str(out), "--repeats", "1"])
    text = capsys.readouterr().out
    assert code == 0 and "openptv" in text
    result = json.loads(out.read_text())["methods"]["openptv"]
    assert result["held_out"]["rms"] < json.loads(out.read_text())["methods"]["linear"]["held_out"]["rms"]
    obs = tmp_path / "obs.csv"
    write_points_csv(obs, points)
    assert main(["reconstruct", str(out), str(obs), "--method", "openptv", "--out", str(tmp_path / "xyz.csv")]) == 0


def test_without_optv_the_package_imports_and_openptv_says_what_to_install(tmp_path):
    cams, world, pixels = _rig()
    seen = np.isfinite(pixels[0]).all(axis=1) & np.isfinite(pixels[1]).all(axis=1)
    csv = tmp_path / "points.csv"
    write_points_csv(csv, MultiViewPoints(world[seen], *[p[seen] for p in pixels]))
    code = textwrap.dedent(f"""
        import sys
        sys.modules["optv"] = None  # as if it were not installed
        import stereocal.methods, stereocal.openptv
        from stereocal.cli import main
        sys.exit(main(["calibrate", {str(csv)!r}, "--image-size", "1280", "1024", "--methods", "linear,openptv"]))
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().count("\n") == 0 and "pip install optv==0.3.2" in run.stderr


def test_fit_refuses_too_few_points(views):
    world, uv = views
    with pytest.raises(DegenerateConfigurationError, match="at least 8"):
        fit_openptv_camera(world[:7], uv[:7], image_size=SIZE)
    with pytest.raises(InputError, match="pixel_size"):
        fit_openptv_camera(world, uv, image_size=SIZE, pixel_size=-1.0)


def test_calibrate_fits_the_pixel_height_and_flags_a_camera_it_cannot_hold(tmp_path, views, capsys, monkeypatch):
    """calibrate gives no pitch, so its openptv fits the pixel height: a camera with pixels 5 % taller
    is held exactly; with the square nominal pixels (optv 0.3.2 has no aspect ratio of its own) the
    same camera ends above the DLT and is flagged."""
    import stereocal.methods as methods

    world, _ = views
    stretched = OpenPTVCamera(**{**TRUE, "radial": (0.0,) * 3, "decentering": (0.0, 0.0)}, image_size=SIZE,
                              pixel_size=(PIX, PIX * 1.05))
    uv = stretched.project(world)
    inside = ((uv > 0) & (uv < np.subtract(SIZE, 1))).all(axis=1)
    csv, out = tmp_path / "one.csv", tmp_path / "one.json"
    write_points_csv(csv, MultiViewPoints(world[inside], uv[inside]))
    args = ["calibrate", str(csv), "--image-size", *map(str, SIZE), "--methods", "linear,openptv", "--repeats", "1",
            "--json", str(out)]
    assert main(args) == 0
    entry = json.loads(out.read_text())["methods"]["openptv"]
    assert not entry["flags"] and entry["calibration"]["cameras"][0]["rms"] < 1e-6
    monkeypatch.setattr(methods, "OPENPTV_DEFAULTS", {})
    assert main(args) == 0
    capsys.readouterr()
    flags = json.loads(out.read_text())["methods"]["openptv"]["flags"]
    assert len(flags) == 1 and "OpenPTV's model cannot represent" in flags[0]


def test_huge_or_binary_files_are_refused(tmp_path):
    big, binary = tmp_path / "big.ori", tmp_path / "bin.ori"
    big.write_text("1 " * 600_000)
    binary.write_bytes(b"\xff\xfe\x00\x01" * 10)
    for path, what in ((big, "larger than"), (binary, "cannot read it")):
        with pytest.raises(DataFileError, match=what):
            read_openptv(path, None, image_size=SIZE, pixel_size=PIX)


# ---- export / import through the command line -----------------------------------------------------

def test_export_is_read_and_projected_by_liboptv_and_imports_back(tmp_path, capsys):
    """calibrate's openptv on an exact OpenPTV rig whose pixels are 3 % taller, exported with one
    pitch (the width): ptv.par gets the height both cameras need, liboptv's own readers and
    projection give back the study's pixels, and import + reconstruct give back the points."""
    poses = [((300.0, -100.0, 1500.0), (0.07, 0.2, 0.1)), ((-300.0, 100.0, 1500.0), (-0.07, -0.2, -0.1))]
    cams = [OpenPTVCamera(**{**TRUE, "position": p, "angles": a}, image_size=SIZE, pixel_size=(PIX, PIX * 1.03))
            for p, a in poses]
    world = target(200.0, 50.0, (-150.0, -50.0, 50.0, 150.0))
    pixels = [cam.project(world) for cam in cams]
    keep = np.all([((p > 0) & (p < np.subtract(SIZE, 1))).all(axis=1) for p in pixels], axis=0)
    world, pixels = world[keep], [p[keep] for p in pixels]
    csv, cal, folder = tmp_path / "rig.csv", tmp_path / "cal.json", tmp_path / "ptv"
    write_points_csv(csv, MultiViewPoints(world, *pixels))
    size = [*map(str, SIZE)]
    assert main(["calibrate", str(csv), "--image-size", *size, "--methods", "openptv", "--repeats", "1",
                 "--json", str(cal)]) == 0
    assert main(["export", str(cal), "--method", "openptv", "--format", "openptv", "--pixel-size", "0.005",
                 "--out", str(folder)]) == 0
    text = capsys.readouterr().out
    assert "geometric mean" not in text and "0.005 x 0.00515 mm" in text
    cpar = ControlParams(2)
    cpar.read_control_par(str(folder / "ptv.par"))
    assert np.allclose(cpar.get_pixel_size(), (0.005, 0.005 * 1.03), rtol=1e-9)
    for k in range(2):
        theirs = optv_calibration.Calibration()
        theirs.from_file(str(folder / f"cam{k + 1}.ori"), str(folder / f"cam{k + 1}.addpar"))
        uv = convert_arr_metric_to_pixel(image_coordinates(world, theirs, cpar.get_multimedia_params()), cpar) - 0.5
        assert np.abs(uv - pixels[k]).max() < 1e-5
    back = tmp_path / "back.json"
    files = [str(folder / f"cam{k}.{ext}") for k in (1, 2) for ext in ("ori", "addpar")]
    assert main(["import", "--format", "openptv", *files, "--image-size", *size, "--pixel-size", "0.005",
                 "0.00515", "--out", str(back)]) == 0
    xyz = tmp_path / "xyz.csv"
    assert main(["reconstruct", str(back), str(csv), "--method", "openptv", "--out", str(xyz)]) == 0
    table = pd.read_csv(xyz)
    assert np.abs(table[["X", "Y", "Z"]].to_numpy() - world).max() < 1e-4
    assert main(["import", "--format", "openptv", *files, "--image-size", *size, "--pixel-size", "1", "2", "3",
                 "--out", str(back)]) == 2
    assert "at most its height" in capsys.readouterr().err


def test_export_of_cameras_needing_different_heights_says_so(tmp_path, capsys):
    cams, world, pixels = _rig()
    stretched = OpenPTVCamera(**{**TRUE, "position": (-300.0, 100.0, 1500.0), "angles": (-0.07, -0.2, -0.1)},
                              image_size=SIZE, pixel_size=(PIX, PIX * 1.02))
    pixels = [pixels[0], stretched.project(world)]
    csv, cal = tmp_path / "rig.csv", tmp_path / "cal.json"
    write_points_csv(csv, MultiViewPoints(world, *pixels))
    assert main(["calibrate", str(csv), "--image-size", *map(str, SIZE), "--methods", "openptv", "--repeats", "1",
                 "--json", str(cal)]) == 0
    assert main(["export", str(cal), "--method", "openptv", "--format", "openptv", "--pixel-size", "0.01",
                 "--out", str(tmp_path / "ptv")]) == 0
    text = capsys.readouterr().out
    assert "pixel heights 0.01, 0.0102 mm" in text and "geometric mean 0.0100995" in text
    deviations = [float(line.split("largest deviation ")[1].split()[0]) for line in text.splitlines()
                  if "largest deviation" in line]
    assert len(deviations) == 2 and min(deviations) > 0.1
