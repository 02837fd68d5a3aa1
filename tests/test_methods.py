"""One interface for every method: N cameras, mirrored world frames, calibrations saved and applied again."""

import json
from pathlib import Path

import numpy as np
import pytest

from stereocal.errors import InputError
from stereocal.io import read_points_csv
from stereocal.methods import MirroredCamera, RigModel, camera_from_dict, fit_method
from stereocal.points import MultiViewPoints

from stereocal import reference

REAL = Path(__file__).resolve().parents[1] / "data" / "real"
SIZE = (3026, 2166)


@pytest.fixture(scope="module")
def mirrored(default_data):
    """The default rig's points in a left-handed world frame (Z negated)."""
    flip = np.array([1.0, 1.0, -1.0])
    cal, test = default_data.calibration, default_data.test
    return (MultiViewPoints(cal.world * flip, cal.left, cal.right),
            MultiViewPoints(test.world * flip, test.left, test.right))


@pytest.mark.parametrize("name", ["tsai", "opencv_k1"])
def test_a_left_handed_world_is_mirrored_exactly(default_data, mirrored, name):
    """Fitting in a mirrored frame and mapping back is the same calibration, mirrored."""
    flip = np.array([1.0, 1.0, -1.0])
    plain = fit_method(name, default_data.calibration, image_size=SIZE)
    model = fit_method(name, mirrored[0], image_size=SIZE)
    assert not plain.notes and "left-handed" in model.notes[0]
    assert all(isinstance(c, MirroredCamera) for c in model.cameras)
    X = model.reconstruct_points(mirrored[1])
    np.testing.assert_allclose(X, plain.reconstruct_points(default_data.test) * flip, rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.left.project(mirrored[1].world), plain.left.project(default_data.test.world),
                               atol=1e-9)


@pytest.mark.parametrize("name, options", [("linear", {}), ("paper", {"orders": (3, 2, 3, 3)}), ("tsai", {}),
                                           ("opencv", {})])
def test_saved_cameras_reconstruct_the_same_points(default_data, mirrored, name, options):
    for cal, test in ((default_data.calibration, default_data.test), mirrored):
        model = fit_method(name, cal, image_size=SIZE, **options)
        saved = json.loads(json.dumps(model.to_dict()))
        again = RigModel(name, tuple(camera_from_dict(d) for d in saved["cameras"]))
        X, Y = model.reconstruct_points(test), again.reconstruct_points(test)
        assert np.abs(X - Y).max() <= 1e-9 * np.abs(X).max()


def test_camera_from_dict_names_the_problem():
    with pytest.raises(InputError, match="'model' field"):
        camera_from_dict({"M": []})
    with pytest.raises(InputError, match="unknown model 'spline'"):
        camera_from_dict({"model": "spline"})
    with pytest.raises(InputError, match=r"linear.*M"):
        camera_from_dict({"model": "linear"})
    with pytest.raises(InputError, match="expected a list of 16 coefficients"):
        d = fit_method("paper", read_points_csv(REAL / "bailus_shoot1" / "points.csv"), image_size=(3000, 3000),
                       orders=(2, 2, 2, 2)).to_dict()["cameras"][0]
        d["delta_u"]["order"] = 3
        camera_from_dict(d)


def test_three_real_cameras_choose_their_orders_one_by_one():
    pts = read_points_csv(REAL / "myptv_example" / "points.csv")
    model = fit_method("paper", pts, image_size=(1280, 1024), candidate_orders=(2, 3))
    assert len(model.cameras) == 3 and model.selection["scope"] == "per-camera"
    assert set(model.selection["tried"]) == {"1", "2", "3"}
    X = model.reconstruct_points(pts)
    seen = pts.seen.sum(axis=0)
    assert np.isnan(X[seen < 2]).all() and np.isfinite(X[seen >= 2]).all()
    linear = fit_method("linear", pts, image_size=(1280, 1024)).reconstruct_points(pts)
    # in-sample both are within a few tenths of a mm on this 12 mm deep target
    assert np.nanmax(np.linalg.norm(X - pts.world, axis=1)) < 1.0
    assert np.nanmax(np.linalg.norm(linear - pts.world, axis=1)) < 1.0


def test_the_oracle_needs_one_true_camera_per_camera(default_data):
    with pytest.raises(InputError, match="one per camera"):
        fit_method("oracle", default_data.calibration, image_size=SIZE, truth=(default_data.left,))
    with pytest.raises(InputError, match="unknown method"):
        fit_method("magic", default_data.calibration, image_size=SIZE)


def test_the_linear_model_on_the_central_points_is_the_dlt_of_those_points(default_data):
    """``n_central`` fits the DLT on the central points of each camera (step 1 of the paper).

    The expected points are found one count at a time (:func:`stereocal.reference.central_points`): sorted
    by squared pixel distance to the image centre, the nearest k for the smallest k >= 21 whose
    normalised DLT system, written out in NumPy, passes the package's two documented conditioning
    thresholds; the expected M is eq. (5) solved by numpy.linalg.lstsq on them.
    """
    from stereocal.correction import MIN_CENTRAL_CONDITIONING, MIN_CENTRAL_RIG_CONDITIONING
    from stereocal.linear import normalize_projection

    cal = default_data.calibration
    model = fit_method("linear", cal, image_size=SIZE, formulation="m34", n_central=21)
    everything = fit_method("linear", cal, image_size=SIZE, formulation="m34")
    counts = []
    for cam, uv, full in zip(model.cameras, (cal.left, cal.right), everything.cameras):
        idx = reference.central_points(cal.world, uv, 21, np.array(SIZE) / 2.0, min_own=MIN_CENTRAL_CONDITIONING,
                                       min_rig=MIN_CENTRAL_RIG_CONDITIONING)
        counts.append(len(idx))
        # the raw m34 system has a condition number of ~1.3e6 here (dlt_condition_numbers): any two
        # least-squares solutions of it agree to ~eps * 1e6 = 2e-10 relative (measured: bit for bit)
        expected = normalize_projection(reference.dlt_m34(cal.world[idx], uv[idx]))
        np.testing.assert_allclose(normalize_projection(cam.M), expected, rtol=0, atol=1e-9 * np.abs(expected).max())
        assert not np.allclose(normalize_projection(cam.M), normalize_projection(full.M), rtol=1e-3)
    # the 21 nearest points alone are ill-posed in both cameras (they lie near one face): points were added
    assert all(21 < k < len(cal) for k in counts)
