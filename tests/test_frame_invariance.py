"""Any world frame, any unit (issue 30, item 1): a method's 3-D error and its error bars do not depend on where
the world origin lies or on the world's unit.

The expected value is the same calibration in the study's own frame: the world moved by up to 1e4 times the
target's size and rescaled by 1e-3 to 1e3 must give the same errors (in the new unit, mapped back), the same
propagated sigmas and the same coverage count. The paper's method and the improved variant are the named
exemptions (m34 = 1 fixes the origin's depth, eq. 5): their dependence is measured, not hidden, and their
report says how far the origin lies (test_report_warns_of_a_far_origin).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stereocal.io import write_points_csv
from stereocal.methods import fit_method
from stereocal.numeric import CHI2_95, mahalanobis_squared
from stereocal.scene import Scenario, generate
from stereocal.uncertainty import point_covariances, rig_uncertainties

INVARIANT = ("linear", "radial", "tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted", "soloff", "openptv")
PROPAGATED = ("linear", "radial")
RTOL = 1e-6
#: Through the command line (paper last: its reconstruct is warned of a far origin).
CLI_METHODS = ("linear", "radial", "tsai", "opencv", "soloff", "openptv", "paper")


@pytest.fixture(scope="module")
def rig():
    return generate(Scenario(n_test=0, spacing=25.0))


def _moved(points, offset, scale):
    return points.with_world((points.world + offset) * scale)


def _run(method, cal, test):
    model = fit_method(method, cal, image_size=(3026, 2166))
    error = model.reconstruct_points(test) - test.world
    if method not in PROPAGATED:
        return error, None, None
    X, cov = point_covariances(model, rig_uncertainties(model, cal), test.pixels)
    sigma = np.sqrt(np.linalg.eigvalsh(cov)[:, -1])
    inside = int((mahalanobis_squared(X - test.world, cov) <= CHI2_95[3]).sum())
    return error, sigma, inside


@pytest.fixture(scope="module")
def baseline(rig):
    return {m: _run(m, rig.calibration, rig.test) for m in INVARIANT}


@pytest.mark.parametrize("method", INVARIANT)
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shift=st.floats(0.0, 1e4), direction=st.sampled_from([(1.0, -2.0, 0.5), (-3.0, 0.2, 1.0), (0.0, 0.0, -1.0)]),
       log_scale=st.floats(-3.0, 3.0))
def test_errors_and_error_bars_do_not_depend_on_the_world_frame(rig, baseline, method, shift, direction, log_scale):
    extent = np.ptp(rig.calibration.world, axis=0).max()
    offset = np.asarray(direction) / np.linalg.norm(direction) * shift * extent
    scale = 10.0 ** log_scale
    error, sigma, inside = _run(method, _moved(rig.calibration, offset, scale), _moved(rig.test, offset, scale))
    error_0, sigma_0, inside_0 = baseline[method]
    assert np.abs(error / scale - error_0).max() <= RTOL * np.abs(error_0).max()
    if sigma is not None:
        assert np.abs(sigma / scale - sigma_0).max() <= RTOL * sigma_0.max()
        assert inside == inside_0


def test_the_exemptions_do_depend_on_it(rig):
    """The paper's method fixes m34 = 1 (eq. 5): the origin's depth. Moved 10 target sizes away, its error changes
    by far more than round-off: the exemption is real, not a missing fix."""
    extent = np.ptp(rig.calibration.world, axis=0).max()
    offset = np.array([10.0 * extent, 0.0, 0.0])
    a = fit_method("paper", rig.calibration, image_size=(3026, 2166), orders=(3, 3, 3, 3))
    b = fit_method("paper", _moved(rig.calibration, offset, 1.0), image_size=(3026, 2166), orders=(3, 3, 3, 3))
    ea = a.reconstruct_points(rig.test) - rig.test.world
    eb = b.reconstruct_points(_moved(rig.test, offset, 1.0)) - _moved(rig.test, offset, 1.0).world
    assert np.abs(eb - ea).max() > 1e-3 * np.abs(ea).max()


def _calibrate_json(tmp_path, cal, test, name):
    cal_csv, test_csv, out = tmp_path / f"{name}_cal.csv", tmp_path / f"{name}_test.csv", tmp_path / f"{name}.json"
    write_points_csv(cal_csv, cal, decimals=12)
    write_points_csv(test_csv, test, decimals=12)
    subprocess.run([sys.executable, "-m", "stereocal", "calibrate", str(cal_csv), "--image-size", "3026", "2166",
                    "--test", str(test_csv), "--methods", ",".join(CLI_METHODS), "--pixel-sigma", "0.3",
                    "--json", str(out), "--quiet"], check=True, capture_output=True)
    return json.loads(out.read_text())


def test_georeferenced_metres_through_the_command_line(rig, tmp_path):
    """A quarter of the scenario in metres plus (500000, 5000000, 100), written with 12 decimals, gives every
    invariant method's test errors and coverage of the millimetre file to 1e-3 relative."""
    quarter = np.arange(0, len(rig.calibration), 4)
    cal, test = rig.calibration.subset(quarter), rig.test.subset(np.arange(0, len(rig.test), 4))
    offset = np.array([500000.0, 5000000.0, 100.0])
    mm = _calibrate_json(tmp_path, cal, test, "mm")
    metres = _calibrate_json(tmp_path, cal.with_world(cal.world / 1000 + offset),
                             test.with_world(test.world / 1000 + offset), "m")
    for method in CLI_METHODS[:-1]:
        a, b = mm["methods"][method]["test"], metres["methods"][method]["test"]
        for key in ("mean", "median", "rms", "max"):
            assert b[key] * 1000 == pytest.approx(a[key], rel=1e-3), (method, key)
        if "coverage95" in a:
            assert b["coverage95"] == a["coverage95"]
    obs = tmp_path / "m_test.csv"
    for method, warned in (("paper", True), ("radial", False)):
        done = subprocess.run([sys.executable, "-m", "stereocal", "reconstruct", str(tmp_path / "m.json"), str(obs),
                               "--method", method, "--out", str(tmp_path / f"{method}.csv")],
                              capture_output=True, text=True, check=True)
        assert ("target sizes from its points: paper fixes m34 = 1" in done.stdout) == warned, done.stdout
    done = subprocess.run([sys.executable, "-m", "stereocal", "reconstruct", str(tmp_path / "mm.json"),
                           str(tmp_path / "mm_test.csv"), "--method", "paper", "--out", str(tmp_path / "near.csv")],
                          capture_output=True, text=True, check=True)
    assert "m34 = 1" not in done.stdout  # the study's frame: 0.34 target sizes


def test_report_says_how_far_the_origin_lies(rig):
    """The exemptions' report gives the origin's distance from the points in target sizes, and warns beyond
    FAR_ORIGIN; the invariant methods alone get no warning."""
    from stereocal.report import FAR_ORIGIN, calibration_report, origin_distance

    cal = rig.calibration.subset(np.arange(0, len(rig.calibration), 3))
    diagonal = np.linalg.norm(np.ptp(cal.world, axis=0))
    centre = cal.world.mean(axis=0)
    assert origin_distance(cal.world) == pytest.approx(np.linalg.norm(centre) / diagonal)
    far = cal.with_world(cal.world - centre + np.array([2 * FAR_ORIGIN * diagonal, 0.0, 0.0]))
    near = cal.with_world(cal.world - centre + np.array([0.5 * FAR_ORIGIN * diagonal, 0.0, 0.0]))
    for points, warned in ((far, True), (near, False)):
        result = calibration_report(points, image_size=(3026, 2166), methods=("linear", "paper"), folds=2, repeats=1)
        assert result["origin_distance"] == pytest.approx(2 * FAR_ORIGIN if warned else 0.5 * FAR_ORIGIN)
        assert any("m34 = 1" in n for n in result["notes"]) == warned
    result = calibration_report(far, image_size=(3026, 2166), methods=("linear", "radial"), folds=2, repeats=1)
    assert not any("m34 = 1" in n for n in result["notes"])
