"""Peer file formats: each written camera read back by the peer's own reader, and malformed peer files."""

import json
import re

import cv2
import numpy as np
import pytest

from stereocal.baselines.soloff import TERM_NAMES
from stereocal.conversion import box_grid
from stereocal.errors import DataFileError, InputError
from stereocal.formats import export_calibration, import_calibration, output_names
from stereocal.io import read_points_csv
from stereocal.methods import fit_method
from stereocal.report import FORMAT
from stereocal.saved import read_calibration
from test_soloff import propvt_F

SIZE = (3026, 2166)


def saved_from(models: dict, points, sizes=SIZE):
    """A calibration JSON as calibrate --json writes it (only what export reads), then validated."""
    obj = {"format": FORMAT, "cameras": list(points.names), "image_size": [list(sizes)] * points.n_cameras,
           "world_box": [points.world.min(axis=0).tolist(), points.world.max(axis=0).tolist()],
           "methods": {name: {"calibration": json.loads(json.dumps(m.to_dict()))} for name, m in models.items()}}
    return read_calibration(obj, "calib.json")


@pytest.fixture(scope="module")
def scenario():
    points = read_points_csv("data/scenario_calibration.csv")
    names = ("opencv", "opencv_k1", "opencv_tilted", "linear", "soloff")
    models = {n: fit_method(n, points, image_size=SIZE) for n in names}
    return points, models, saved_from(models, points)


def _inside(uv, size=SIZE):
    return ((uv >= -0.5) & (uv <= np.array(size) - 0.5)).all(axis=1)


def cv_project(path, world):
    """The peer's reader: cv2.FileStorage and cv2.projectPoints, nothing of stereocal."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    K, dist = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
    R, T = fs.getNode("R").mat(), fs.getNode("T").mat()
    size = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
    fs.release()
    uv, _ = cv2.projectPoints(world.reshape(-1, 1, 3), cv2.Rodrigues(R)[0], T, K, dist)
    return uv.reshape(-1, 2), size, K


@pytest.mark.parametrize("method", ["opencv", "opencv_k1", "opencv_tilted"])
def test_opencv_models_are_exact_in_opencv_files(scenario, method, tmp_path):
    points, models, saved = scenario
    lines = export_calibration(saved, method, "opencv", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam1.yml", "cam2.yml"]
    world = box_grid(saved.world_box)
    for k, cam in enumerate(models[method].cameras):
        uv, size, _ = cv_project(tmp_path / f"cam{k + 1}.yml", world)
        assert size == SIZE
        assert np.abs(uv - cam.project(world)).max() < 1e-6
    assert all("exact" in line for line in lines)
    # and read back into a calibration: the same cameras
    result, _ = import_calibration("opencv", [tmp_path / "cam1.yml", tmp_path / "cam2.yml"])
    back = read_calibration(result, "imported.json").model("opencv")
    for a, b in zip(back.cameras, models[method].cameras):
        assert np.abs(a.project(world) - b.project(world)).max() < 1e-6


def test_a_skewed_dlt_is_fitted_and_its_deviation_reported(scenario, tmp_path):
    points, models, saved = scenario
    lines = export_calibration(saved, "linear", "opencv", tmp_path)
    world = box_grid(saved.world_box)
    for k, (line, cam) in enumerate(zip(lines, models["linear"].cameras)):
        uv, _, K = cv_project(tmp_path / f"cam{k + 1}.yml", world)
        assert K[0, 1] == 0.0
        true = np.linalg.norm(uv - cam.project(world), axis=1)[_inside(cam.project(world))].max()
        reported = float(re.search(r"inside the image: ([0-9.e+-]+) px", line).group(1))
        assert "not OpenCV's model" in line and true > 0.01
        assert reported == pytest.approx(true, rel=2e-3)


def test_a_left_handed_world_frame_is_refused_for_opencv(tmp_path):
    points = read_points_csv("data/real/bailus_shoot1/corners.csv")
    models = {m: fit_method(m, points, image_size=(3000, 3000)) for m in ("opencv", "linear")}
    saved = saved_from(models, points, (3000, 3000))
    for method in models:
        with pytest.raises(InputError, match="left-handed"):
            export_calibration(saved, method, "opencv", tmp_path)
    assert not list(tmp_path.iterdir())


def test_soloff_files_are_read_by_propvt_loadtxt_and_F(scenario, tmp_path):
    points, models, saved = scenario
    export_calibration(saved, "soloff", "soloff", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(output_names("soloff", 2))
    world = box_grid(saved.world_box)
    for k, cam in enumerate(models["soloff"].cameras):
        ax, ay = (np.loadtxt(tmp_path / f"soloff_c{k}{a}.txt") for a in "xy")  # proPTV's own reader
        assert ax.shape == (19,) and ax[TERM_NAMES.index("XYZ")] == 0.0
        uv = np.column_stack([propvt_F(world, ax), propvt_F(world, ay)])
        assert np.abs(uv - cam.project(world)).max() < 1e-9
    assert np.array_equal(np.loadtxt(tmp_path / "soloff_volume.txt"), saved.world_box)


def test_soloff_import_reconstructs_as_the_original(scenario, tmp_path):
    points, models, saved = scenario
    export_calibration(saved, "soloff", "soloff", tmp_path)
    result, lines = import_calibration("soloff", sorted(tmp_path.iterdir()), image_size=SIZE)
    assert "XYZ zero" in lines[0]
    back = read_calibration(json.loads(json.dumps(result)), "imported.json").model("soloff")
    test = read_points_csv("data/scenario_test.csv")
    X0 = models["soloff"].reconstruct(*test.pixels)
    assert np.abs(back.reconstruct(*test.pixels) - X0).max() < 1e-9 * 200.0  # the box is 200 mm


@pytest.mark.parametrize("method", ["opencv", "linear"])
def test_other_models_are_fitted_as_soloff_polynomials(scenario, method, tmp_path):
    points, models, saved = scenario
    lines = export_calibration(saved, method, "soloff", tmp_path)
    world = box_grid(saved.world_box)
    cam = models[method].cameras[0]
    ax, ay = (np.loadtxt(tmp_path / f"soloff_c0{a}.txt") for a in "xy")
    true = np.linalg.norm(np.column_stack([propvt_F(world, ax), propvt_F(world, ay)]) - cam.project(world), axis=1)
    reported = float(re.search(r"inside the image: ([0-9.e+-]+) px", lines[0]).group(1))
    assert "not a Soloff polynomial" in lines[0]
    assert reported == pytest.approx(true[_inside(cam.project(world))].max(), rel=2e-3)


# --------------------------------------------------------------------------------------
# malformed peer files
# --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def good_yaml(scenario, tmp_path_factory):
    folder = tmp_path_factory.mktemp("yml")
    export_calibration(scenario[2], "opencv", "opencv", folder)
    return (folder / "cam1.yml").read_text()


def _matrix_block(key, rows, cols, data):
    return f"{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {data} ]\n"


def _replace(text, key, block):
    return re.sub(rf"^{key}: !!opencv-matrix\n(?:   .*\n|       .*\n)+", block, text, flags=re.M)


@pytest.mark.parametrize("edit, message", [
    (lambda t: _replace(t, "R", ""), r"key 'R' is missing"),
    (lambda t: _replace(t, "T", _matrix_block("T", 3, 1, "1., .nan, 3.")), r"key 'T': contains a value that is not finite"),
    (lambda t: _replace(t, "distortion_coefficients", _matrix_block("distortion_coefficients", 3, 1, "0., 0., 0.")),
     r"key 'distortion_coefficients': 3 values"),
    (lambda t: _replace(t, "R", _matrix_block("R", 3, 3, "1., 0.01, 0., 0., 1., 0., 0., 0., 1.")),
     r"key 'R': not orthonormal"),
    (lambda t: _replace(t, "R", _matrix_block("R", 3, 3, "1., 0., 0., 0., 1., 0., 0., 0., -1.")),
     r"key 'R': a reflection"),
    (lambda t: _replace(t, "camera_matrix", _matrix_block("camera_matrix", 3, 3, "3000., 2., 1500., 0., 3000., 1000., 0., 0., 1.")),
     r"key 'camera_matrix': a skew"),
    (lambda t: _replace(t, "T", _matrix_block("T", 2, 1, "1., 2.")), r"key 'T': expected 3 values"),
    (lambda t: _replace(t, "T", _matrix_block("T", 3, 1, "1., 2.")), r"key 'T': the matrix's data do not match"),
    (lambda t: t.replace("image_width: 3026", "image_width: -4"), r"key 'image_width': expected a positive integer"),
    (lambda t: t.replace("image_height: 2166\n", ""), r"key 'image_height' is missing"),
    (lambda t: t.replace("   data: [ 3", "   data: [ 3 3", 1), r"line \d+: "),
    (lambda t: "not yaml at all", r"not an OpenCV FileStorage"),
])
def test_malformed_opencv_files_name_file_and_key(good_yaml, tmp_path, edit, message):
    path = tmp_path / "cam1.yml"
    path.write_text(edit(good_yaml))
    with pytest.raises(DataFileError, match=f"^{re.escape(str(path))}: {message}") as exc:
        import_calibration("opencv", [path])
    assert "\n" not in str(exc.value)


@pytest.fixture()
def soloff_folder(scenario, tmp_path):
    export_calibration(scenario[2], "soloff", "soloff", tmp_path)
    return tmp_path


@pytest.mark.parametrize("edit, message", [
    (lambda lines: lines[:-1], r"18 row\(s\), expected 19 \(proPTV's 19 Soloff terms\)"),
    (lambda lines: lines + ["1.0"], r"line 21: more than 19 rows"),
    (lambda lines: lines[:5] + ["nan"] + lines[6:], r"line 6: a value that is not finite"),
    (lambda lines: lines[:5] + ["1.0 2.0"] + lines[6:], r"line 6: expected 1 number\(s\), got 2"),
    (lambda lines: lines[:5] + ["abc"] + lines[6:], r"line 6: not a number"),
])
def test_malformed_soloff_files_name_file_and_line(soloff_folder, edit, message):
    path = soloff_folder / "soloff_c1y.txt"
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(DataFileError, match=f"^{re.escape(str(path))}: {message}"):
        import_calibration("soloff", sorted(soloff_folder.iterdir()))


def test_soloff_import_needs_every_file(soloff_folder):
    files = sorted(soloff_folder.iterdir())
    with pytest.raises(InputError, match="needs both soloff_c1x.txt and soloff_c1y.txt"):
        import_calibration("soloff", [f for f in files if f.name != "soloff_c1y.txt"])
    with pytest.raises(InputError, match="needs soloff_volume.txt"):
        import_calibration("soloff", [f for f in files if "volume" not in f.name])
    with pytest.raises(InputError, match="given twice"):
        import_calibration("soloff", files + [files[0]])
    volume = soloff_folder / "soloff_volume.txt"
    volume.write_text("200 0 0\n0 200 200\n")
    with pytest.raises(DataFileError, match="Vmin must lie below Vmax"):
        import_calibration("soloff", files)


def test_openptv_without_its_module_says_what_is_missing(scenario, tmp_path, monkeypatch):
    import sys

    import stereocal

    monkeypatch.delattr(stereocal, "openptv", raising=False)
    monkeypatch.setitem(sys.modules, "stereocal.openptv", None)  # as without the module or without optv
    with pytest.raises(InputError, match="--format openptv: OpenPTV's files need stereocal.openptv"):
        export_calibration(scenario[2], "opencv", "openptv", tmp_path, pixel_size=0.01)
    with pytest.raises(InputError, match="--format openptv: OpenPTV's files need stereocal.openptv"):
        import_calibration("openptv", [tmp_path / "cam1.ori", tmp_path / "cam1.addpar"], image_size=SIZE,
                           pixel_size=0.01)
