"""The Soloff volume polynomial: exact recovery, exact reconstruction, frame invariance, dropped terms."""

import numpy as np
import pytest

from stereocal.baselines.soloff import (TERM_NAMES, TERMS, SoloffCamera, determined_terms, fit_soloff_camera,
                                        soloff_design, substitute)
from stereocal.errors import DegenerateConfigurationError, InputError, StereocalError
from stereocal.io import read_points_csv
from stereocal.methods import RigModel, camera_from_dict, fit_method
from stereocal.points import MultiViewPoints
from stereocal.report import calibration_report, format_report


def propvt_F(XYZ, a):
    """proPTV's ``F`` (code/main/functions/soloff.py), transcribed term by term: the oracle of the order."""
    X, Y, Z = XYZ[:, 0], XYZ[:, 1], XYZ[:, 2]
    return (a[0] + X * (X * (a[9] * X + a[11] * Y + a[14] * Z + a[4]) + a[13] * Y * Z + a[6] * Y + a[7] * Z + a[1])
            + Y * (Y * (a[12] * X + a[10] * Y + a[15] * Z + a[5]) + a[8] * Z + a[2])
            + Z * (Z * (a[17] * X + a[18] * Y + a[16]) + a[3]))


def volume_grid(depths=(0.0, 20.0, 45.0, 60.0), offset=(30.0, -20.0, 10.0)):
    """A 6 x 6 grid of X, Y on every depth: a target traversed in Z, as Soloff's."""
    t = np.linspace(-50.0, 50.0, 6)
    X, Y, Z = np.meshgrid(t, t * 0.8, np.asarray(depths), indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]) + offset


def random_coefficients(rng, extent=50.0):
    """Coefficients whose every term moves the pixel by tens of px over the volume."""
    degree = np.array([sum(e) for e in TERMS])
    return rng.uniform(-1, 1, (2, 19)) * 40.0 / extent ** degree + np.array([[900.0], [600.0]]) * (degree == 0)


def test_term_order_is_propvt_F():
    rng = np.random.default_rng(0)
    xyz, a = rng.normal(size=(30, 3)), rng.normal(size=19)
    assert np.allclose(soloff_design(xyz) @ a, propvt_F(xyz, a), rtol=0, atol=1e-12)
    assert TERM_NAMES[13] == "XYZ" and TERM_NAMES[16] == "Z^2" and len(TERM_NAMES) == 19


def test_exact_data_recovers_the_coefficients():
    rng = np.random.default_rng(1)
    world, a = volume_grid(), random_coefficients(rng)
    image = np.column_stack([propvt_F(world, a[0]), propvt_F(world, a[1])])
    cam = fit_soloff_camera(world, image)
    assert cam.dropped == ()
    raw = cam.raw_coefficients()
    assert np.abs(raw - a).max() <= 1e-9 * np.abs(a).max(axis=1, keepdims=True).min()
    assert np.allclose(raw / a, 1.0, rtol=0, atol=1e-9)  # every coefficient, relative to itself
    assert cam.rms < 1e-9


def test_substitute_is_a_change_of_variables():
    rng = np.random.default_rng(2)
    coef, xyz = rng.normal(size=19), rng.normal(size=(20, 3))
    a, b = np.array([2.0, 0.5, -3.0]), np.array([1.0, -2.0, 0.25])
    assert np.allclose(soloff_design(xyz) @ substitute(coef, a, b), propvt_F(xyz * a + b, coef), rtol=1e-12)


def _exact_rig(rng):
    """Two Soloff cameras fitted to the default pinhole rig on a volume: realistic, invertible polynomials."""
    from stereocal.scene import paper_rig

    left, right = paper_rig()
    world = volume_grid(depths=(0.0, 40.0, 80.0, 120.0), offset=(100.0, 100.0, 40.0)) * [1.5, 1.5, 1.0]
    return world, [fit_soloff_camera(world, cam.project(world)) for cam in (left, right)]


def test_reconstruction_is_exact_at_zero_noise():
    rng = np.random.default_rng(3)
    world, truth = _exact_rig(rng)
    calib = MultiViewPoints(world, *[c.project(world) for c in truth])
    rig = fit_method("soloff", calib, image_size=(3026, 2166))
    test = world[::7] + rng.uniform(-5, 5, (len(world[::7]), 3))
    X = rig.reconstruct(*[c.project(test) for c in truth])
    assert np.abs(X - test).max() < 1e-9 * np.ptp(world, axis=0).max()
    # the start alone (the DLT's triangulation) is far off: the iteration does the work
    from stereocal.triangulation import triangulate

    start = triangulate([c.M for c in rig.cameras], [c.project(test) for c in truth])
    assert np.abs(start - test).max() > 1e-3


def test_a_point_seen_by_one_camera_is_empty():
    world, truth = _exact_rig(np.random.default_rng(4))
    rig = RigModel("soloff", tuple(truth))
    uv = [c.project(world[:3]) for c in truth]
    uv[1][1] = np.nan
    X = rig.reconstruct(*uv)
    assert np.isnan(X[1]).all() and np.isfinite(X[[0, 2]]).all()


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_invariant_to_translating_and_scaling_the_world(scale):
    calib = read_points_csv("data/scenario_calibration.csv")
    test = read_points_csv("data/scenario_test.csv")
    base = fit_method("soloff", calib, image_size=(3026, 2166))
    moved = MultiViewPoints(calib.world * scale + 1e5, *calib.pixels)
    rig = fit_method("soloff", moved, image_size=(3026, 2166))
    X0 = base.reconstruct(*test.pixels)
    X1 = (rig.reconstruct(*test.pixels) - 1e5) / scale
    assert np.abs(X1 - X0).max() <= 1e-6 * np.ptp(calib.world, axis=0).max()
    assert all(c.dropped == ("XYZ",) for c in rig.cameras)
    for a, b in zip(base.cameras, rig.cameras):
        assert np.allclose(a.project(test.world), b.project(test.world * scale + 1e5), rtol=0, atol=1e-6)


def _local(world):
    c = world.mean(axis=0)
    return soloff_design((world - c) / np.sqrt(((world - c) ** 2).mean(axis=0)))


def test_cube_drops_xyz_only():
    calib = read_points_csv("data/scenario_calibration.csv")
    kept = determined_terms(_local(calib.world))
    assert [n for n, k in zip(TERM_NAMES, kept) if not k] == ["XYZ"]
    cam = fit_soloff_camera(*calib.view(0))
    assert cam.raw_coefficients()[:, TERM_NAMES.index("XYZ")].tolist() == [0.0, 0.0]
    assert "XYZ dropped" in cam.warnings[0] and cam.describe() == "18/19 terms*"


def test_two_perpendicular_planes_drop_the_multiples_of_xz():
    t = np.linspace(0, 100, 8)
    a, b = (g.ravel() for g in np.meshgrid(t, t))
    world = np.vstack([np.column_stack([0 * a, a, b]), np.column_stack([a + 5, b, 0 * a])]) + [1e4, -3, 7]
    kept = determined_terms(_local(world - [1e4, -3, 7]))  # the planes X = 0 and Z = 0 in this frame
    assert sorted(n for n, k in zip(TERM_NAMES, kept) if not k) == sorted(["XZ", "XYZ", "X^2Z", "XZ^2"])


def test_two_depths_drop_the_squares_of_z_and_three_keep_everything():
    two = volume_grid(depths=(0.0, 30.0))
    dropped = [n for n, k in zip(TERM_NAMES, determined_terms(_local(two))) if not k]
    assert sorted(dropped) == sorted(["Z^2", "XZ^2", "YZ^2"])
    assert determined_terms(_local(volume_grid(depths=(0.0, 30.0, 50.0)))).all()
    # planar-ish: a third depth 1e-4 of the spacing away still determines Z^2 (per-axis scaling); 1e-7 of it does not
    assert determined_terms(_local(volume_grid(depths=(0.0, 30.0, 30.0 * (1 + 1e-4))))).all()
    near = determined_terms(_local(volume_grid(depths=(0.0, 30.0, 30.0 * (1 + 1e-7)))))
    assert sorted(n for n, k in zip(TERM_NAMES, near) if not k) == sorted(["Z^2", "XZ^2", "YZ^2"])


def test_myptv_determines_all_terms_and_bailus_fifteen():
    myptv = read_points_csv("data/real/myptv_example/points.csv")
    assert all(determined_terms(_local(myptv.view(c)[0])).all() for c in range(3))
    bailus = read_points_csv("data/real/bailus_shoot1/corners.csv")
    assert determined_terms(_local(bailus.world)).sum() == 15


def test_report_flags_the_dropped_terms():
    calib = read_points_csv("data/scenario_calibration.csv")
    result = calibration_report(calib.subset(np.arange(0, len(calib), 3)), image_size=(3026, 2166),
                                methods=["soloff"], folds=3, repeats=1)
    entry = result["methods"]["soloff"]
    assert entry["orders"] == "L 18/19 terms*, R 18/19 terms*"
    assert sum("XYZ dropped" in f for f in entry["flags"]) == 2
    text = "\n".join(format_report(result))
    assert "soloff: camera L: the target determines 18 of the 19 Soloff terms" in text


def test_dict_round_trip_and_malformed_fields():
    world, (cam, _) = _exact_rig(np.random.default_rng(5))
    d = cam.to_dict()
    back = camera_from_dict(d)
    assert np.array_equal(back.project(world), cam.project(world))
    for change, message in [({"terms": list(TERM_NAMES[::-1])}, "terms"), ({"u": [1.0] * 18}, "u"),
                            ({"v": [float("nan")] * 19}, "v"), ({"scale": [1.0, 0.0, 1.0]}, "scale"),
                            ({"dropped": ["W"]}, "dropped"), ({"dropped": ["XYZ"]}, "dropped term"),
                            ({"M": [[0.0] * 4] * 3}, "M")]:
        with pytest.raises(InputError, match=message):
            camera_from_dict({**d, **change})
    del d["centre"]
    with pytest.raises(InputError, match="centre"):
        camera_from_dict(d)


def test_correct_is_refused_and_too_few_points():
    world, (cam, _) = _exact_rig(np.random.default_rng(6))
    with pytest.raises(InputError, match="no image correction"):
        cam.correct(np.zeros((2, 2)))
    with pytest.raises(DegenerateConfigurationError, match="at least 20"):
        fit_soloff_camera(world[:19], cam.project(world[:19]))


def test_a_point_that_cannot_be_reconstructed_is_raised_or_left_empty():
    world, truth = _exact_rig(np.random.default_rng(7))
    rig = RigModel("soloff", tuple(truth))
    uv = [c.project(world[:2]) for c in truth]
    uv[0][0] = [1e9, -1e9]  # far outside anything the polynomial reaches
    X = rig.reconstruct(*uv, degenerate="nan")
    assert np.isnan(X[0]).all() and np.allclose(X[1], world[1], rtol=0, atol=1e-8)
    with pytest.raises(StereocalError):
        rig.reconstruct(*uv)


def test_rig_model_asks_the_cameras_class_to_reconstruct():
    class Own:
        M = np.hstack([np.eye(3), np.zeros((3, 1))])

        def correct(self, pixels):
            return pixels

        @classmethod
        def reconstruct_rig(cls, cameras, pixels, *, degenerate):
            return np.full((len(pixels[0]), 3), 7.0 if degenerate == "nan" else 8.0)

    uv = np.zeros((2, 2))
    assert (RigModel("x", (Own(), Own())).reconstruct(uv, uv, degenerate="nan") == 7.0).all()
    from stereocal.methods import LinearCamera

    mixed = RigModel("x", (Own(), LinearCamera(np.hstack([np.eye(3), [[1.0], [0.0], [0.0]]]))))
    assert not (mixed.reconstruct(uv + 0.1, uv + 0.2) == 7.0).any()  # mixed classes: the generic triangulation


def propvt_gradient(P, a):
    """proPTV's dFdx, dFdy, dFdz (code/main/functions/soloff.py), transcribed."""
    X, Y, Z = P
    return np.array([
        3 * a[9] * X**2 + 2 * a[11] * X * Y + 2 * a[14] * X * Z + 2 * a[4] * X + a[12] * Y**2 + a[13] * Y * Z
        + a[6] * Y + a[17] * Z**2 + a[7] * Z + a[1],
        a[11] * X**2 + 2 * a[12] * X * Y + a[13] * X * Z + a[6] * X + 3 * a[10] * Y**2 + 2 * a[15] * Y * Z
        + 2 * a[5] * Y + a[18] * Z**2 + a[8] * Z + a[2],
        2 * Z * (a[17] * X + a[18] * Y + a[16]) + X * (a[14] * X + a[13] * Y + a[7]) + Y * (a[15] * Y + a[8]) + a[3]])


def test_triangulation_is_propvt_newton_iterated_to_convergence():
    """On noisy pixels (a non-zero residual): the same least-squares point as proPTV's NewtonSoloff_Triangulation,
    run from the volume's centre with 30 steps instead of its 3."""
    calib = read_points_csv("data/scenario_calibration.csv")
    test = read_points_csv("data/scenario_test.csv")
    rig = fit_method("soloff", calib, image_size=(3026, 2166))
    raws = [c.raw_coefficients() for c in rig.cameras]
    ours = rig.reconstruct(*test.pixels)
    for i in range(len(test)):
        P = np.array([100.0, 100.0, 100.0])
        for _ in range(30):
            cost = np.ravel([[propvt_F(P[None], a[0])[0] - uv[i, 0], propvt_F(P[None], a[1])[0] - uv[i, 1]]
                             for a, uv in zip(raws, test.pixels)])
            J = np.array([g for a in raws for g in (propvt_gradient(P, a[0]), propvt_gradient(P, a[1]))])
            P = P + np.linalg.lstsq(J, -cost, rcond=None)[0]
        assert np.abs(P - ours[i]).max() < 1e-8
