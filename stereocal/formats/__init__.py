"""Calibrations that travel: a saved calibration written in a peer's camera files, and read back.

What ``python -m stereocal export`` and ``import`` run. One module per format
holds its files' text and checks (:mod:`.opencv_yaml`, :mod:`.soloff_files`;
OpenPTV's ``.ori``/``.addpar``/``ptv.par`` live in :mod:`stereocal.openptv`);
this module chooses, per camera, whether the format holds the camera's model
exactly or must be fitted to it over the calibrated box
(:mod:`stereocal.conversion`, with the largest deviation reported), names the
files in camera order, and builds a calibration JSON (format
``stereocal-calibration/1``, what ``reconstruct`` reads) from a peer's files.

=========  ==========================================  ===============================================
format     files (camera ``k`` from 1, proPTV's from 0)  holds exactly
=========  ==========================================  ===============================================
opencv     ``cam{k}.yml``                              ``opencv``, ``opencv_k1``, ``opencv_tilted``
soloff     ``soloff_c{k-1}x.txt``, ``..y.txt``,         ``soloff``
           ``soloff_volume.txt``
openptv    ``cam{k}.ori``, ``cam{k}.addpar``,           ``openptv``
           ``ptv.par``
=========  ==========================================  ===============================================

Every other model is fitted; a left-handed world frame (a
:class:`~stereocal.methods.MirroredCamera`, or a fit whose points are
left-handed) is refused for OpenCV, whose ``R`` must be a rotation. The pixel
convention of OpenCV and proPTV is the project's (centre of the top-left pixel
at (0, 0)); OpenPTV's metric, centred, y-up image is :mod:`stereocal.openptv`'s
to convert.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..baselines import OpenCVCamera
from ..baselines.soloff import SoloffCamera, soloff_design
from ..conversion import GRID_STEPS, box_grid, box_samples, max_deviation, opencv_from_model, soloff_from_model
from ..errors import DataFileError, InputError
from ..io import replacing
from ..linear import fit_dlt
from ..methods import MirroredCamera
from ..points import default_camera_names
from ..report import FORMAT
from ..validation import as_image_size, as_world_box
from . import opencv_yaml, soloff_files

__all__ = ["FORMATS", "output_names", "export_calibration", "import_calibration", "MAX_FILE_BYTES"]

FORMATS = ("opencv", "openptv", "soloff")
#: Largest peer file read (a camera file is a few kB).
MAX_FILE_BYTES = 1_000_000


def output_names(fmt: str, n_cameras: int) -> list[str]:
    """The files ``export`` writes for ``n_cameras`` cameras, in camera order."""
    if fmt == "opencv":
        return [f"cam{k + 1}.yml" for k in range(n_cameras)]
    if fmt == "soloff":
        return ([soloff_files.coefficient_name(k, a) for k in range(n_cameras) for a in "xy"]
                + [soloff_files.VOLUME_NAME])
    if fmt == "openptv":
        return [f"cam{k + 1}.{ext}" for k in range(n_cameras) for ext in ("ori", "addpar")] + ["ptv.par"]
    raise InputError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")


def _read_text(path) -> str:
    path = Path(path)
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise DataFileError(f"{path}: larger than {MAX_FILE_BYTES} bytes; not a camera file")
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataFileError(f"{path}: not UTF-8 text") from None
    except IsADirectoryError:
        raise DataFileError(f"{path}: is a folder, not a camera file") from None
    except OSError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None


def _need(value, what: str, source: str):
    if value is None:
        how = ("calibrate again with this version; files imported from OpenCV carry none"
               if what.startswith("calibrated box") else
               "calibrate again with this version, or import with --image-size")
        raise InputError(f"{source}: has no {what}, which this export needs ({how})")
    return value


def _undetermined(camera) -> str:
    """A fitted camera's caveat: terms its target did not determine (zero) shape it off the target's surfaces."""
    dropped = getattr(camera, "dropped", ())
    return (f" (its {', '.join(dropped)} were not determined by the calibration target and are 0: off the target's "
            "surfaces the model itself is a guess)" if dropped else "")


def _file_deviation(project_file, camera, box, image_size) -> str:
    """``"; largest deviation ..."``: the written camera, read back, against the model over the box grid."""
    if box is None:
        return ""
    world, uv = box_samples(camera, box, image_size)
    deviation = max_deviation(project_file, world, uv)
    return f"{deviation:.3g} px" + (" (more than 1 px: the file does not hold this calibration over the whole box)"
                                    if deviation > 1.0 else "")


# --------------------------------------------------------------------------------------
# export
# --------------------------------------------------------------------------------------

def _opencv_texts(saved, model, name: str) -> tuple[dict, list[str]]:
    sizes = _need(saved.image_sizes, "image size per camera", saved.source)
    texts, lines = {}, []
    for k, (cam, cam_name, size) in enumerate(zip(model.cameras, saved.names, sizes)):
        file = output_names("opencv", len(model.cameras))[k]
        who = f"camera {cam_name or 1}"
        if isinstance(cam, MirroredCamera):
            raise InputError(f"--format opencv: {who} of {name} was fitted with Z mirrored (the world frame is "
                             "left-handed relative to its image): OpenCV's R must be a rotation and no rotation maps "
                             "that frame; negate Z of the world points and calibrate again")
        if isinstance(cam, OpenCVCamera):
            ocv, how = cam, f"OpenCV's {cam.model} model, exact"
        else:
            box = _need(saved.world_box, "calibrated box (world_box)", saved.source)
            try:
                ocv, _ = opencv_from_model(cam, image_size=size, world_box=box)
            except InputError as exc:
                raise InputError(f"--format opencv: {who} of {name}: {exc}") from None
            how = f"{name} is not OpenCV's model: OpenCV's full model fitted over the calibrated box" + _undetermined(cam)
        texts[file] = opencv_yaml.dumps(ocv, size, comments=(
            f"stereocal export: {name}, {who}; {how}",
            "R, T: world to camera (x_cam = R X + T); pixels: origin top-left, centre of the top-left pixel at (0, 0)"))
        back = opencv_yaml.loads(texts[file], file)[0]
        check = _file_deviation(back.project, cam, saved.world_box, size)
        lines.append(f"{file}: {who}, {how}" + (f"; read back by cv2.FileStorage and projected by cv2.projectPoints, "
                                                f"largest deviation from {name} over the {GRID_STEPS}^3 grid points of "
                                                f"the calibrated box inside the image: {check}" if check else ""))
    return texts, lines


def _soloff_texts(saved, model, name: str) -> tuple[dict, list[str]]:
    box = saved.world_box
    texts, lines = {}, []
    for k, (cam, cam_name) in enumerate(zip(model.cameras, saved.names)):
        who = f"camera {cam_name or 1}"
        size = saved.image_sizes[k] if saved.image_sizes else None
        if isinstance(cam, SoloffCamera):
            raw = cam.raw_coefficients()
            how = "the Soloff polynomial, exact" + (f" ({', '.join(cam.dropped)} not determined by the target: 0 "
                                                    "in the file)" if cam.dropped else "")
        else:
            fitted, _ = soloff_from_model(cam, image_size=size, world_box=_need(
                box, "calibrated box (world_box)", saved.source))
            raw = fitted.raw_coefficients()
            how = f"{name} is not a Soloff polynomial: fitted over the calibrated box" + _undetermined(cam)
        for axis, coefficients in zip("xy", raw):
            texts[soloff_files.coefficient_name(k, axis)] = soloff_files.coefficient_text(
                coefficients, comment=f"stereocal export: {name}, {who}, pixel {'u' if axis == 'x' else 'v'}")
        check = _file_deviation(lambda w: soloff_design(w) @ raw.T, cam, box, size)
        lines.append(f"{soloff_files.coefficient_name(k, 'x')}, {soloff_files.coefficient_name(k, 'y')}: {who}, {how}"
                     + (f"; the file's polynomials (in its world frame), largest deviation from {name} over the "
                        f"{GRID_STEPS}^3 grid points of the calibrated box inside the image: {check}" if check else ""))
    texts[soloff_files.VOLUME_NAME] = soloff_files.volume_text(_need(box, "calibrated box (world_box)", saved.source))
    lines.append(f"{soloff_files.VOLUME_NAME}: the calibrated box (proPTV's Vmin, Vmax)")
    return texts, lines


def _openptv_module():
    """:mod:`stereocal.openptv`, imported on first use: it needs ``optv``."""
    try:
        from .. import openptv
    except ImportError as exc:
        raise InputError(f"--format openptv: OpenPTV's files need stereocal.openptv and the optv package, which "
                         f"this installation lacks ({exc}); pip install optv==0.3.2") from None
    return openptv


# ---- OpenPTV dispatch spot (issue 29: wired and tested by the lead after merging the openptv branch) ----
def _export_openptv(saved, model, name: str, folder: Path, *, pixel_size, media=None) -> list[str]:
    """OpenPTV's files of a rig. ``ptv.par`` holds one pixel size for every camera and optv 0.3.2 no
    aspect ratio of its own, so the cameras share one pixel height: the one given, or (one number, the
    width) the geometric mean of the heights the cameras need, each fitted (said when they differ)."""
    openptv = _openptv_module()
    sizes = _need(saved.image_sizes, "image size per camera", saved.source)
    if pixel_size is None:
        raise InputError("--pixel-size: OpenPTV's files need the pixel pitch (mm)")
    pitch, lines, fitted = np.ravel(np.asarray(pixel_size, dtype=float)), [], None
    if pitch.size == 1:
        fitted = [openptv.openptv_from_model(cam, image_size=size, pixel_size=float(pitch[0]), world_box=saved.world_box,
                                             fit_pixel_aspect=True) for cam, size in zip(model.cameras, sizes)]
        needed = [ptv_cam.pixel_size[1] for ptv_cam, _ in fitted]
        height = float(np.exp(np.mean(np.log(needed))))
        if max(abs(h / height - 1) for h in needed) > 1e-9:
            lines.append("ptv.par holds one pixel size for every camera, and optv 0.3.2's model has no aspect "
                         f"ratio of its own: the cameras need pixel heights {', '.join(f'{h:.6g}' for h in needed)} "
                         f"mm, written as their geometric mean {height:.6g} mm (the deviations below include it)")
            fitted = None  # each camera is fitted again with the shared height
        else:
            height = needed[0]  # one height for all: the fits with it are the files' cameras
        pitch = np.array([pitch[0], height])
    names = output_names("openptv", len(model.cameras))
    for k, (cam, size) in enumerate(zip(model.cameras, sizes)):
        ptv_cam, deviation = fitted[k] if fitted is not None else openptv.openptv_from_model(
            cam, image_size=size, pixel_size=tuple(pitch), world_box=saved.world_box)
        openptv.write_openptv(ptv_cam, folder / names[2 * k], folder / names[2 * k + 1])
        lines.append(f"{names[2 * k]}, {names[2 * k + 1]}: camera {saved.names[k] or 1}, largest deviation "
                     f"{deviation:.3g} px")
    openptv.write_ptv_par(folder / "ptv.par", sizes, tuple(pitch), media)
    return lines + [f"ptv.par: image size, pixel size {pitch[0]:.6g} x {pitch[1]:.6g} mm, media"]


def _import_openptv(files, *, image_size, pixel_size) -> tuple[list, list]:
    openptv = _openptv_module()
    if len(files) % 2 or image_size is None or pixel_size is None:
        raise InputError("import --format openptv: give each camera's .ori and .addpar, in camera order, with "
                         "--image-size and --pixel-size")
    cams = [openptv.read_openptv(files[i], files[i + 1], image_size=image_size, pixel_size=pixel_size)
            for i in range(0, len(files), 2)]
    return cams, [tuple(image_size)] * len(cams)
# ---- end of the OpenPTV dispatch spot ----


def export_calibration(saved, method: str, fmt: str, folder, *, pixel_size=None) -> list[str]:
    """Write ``method`` of a saved calibration in format ``fmt`` into ``folder``; one line per file written.

    Every file's text is made (and checked by the peer's reader) before the first is written.
    """
    model = saved.model(method)
    folder = Path(folder)
    if fmt == "openptv":
        folder.mkdir(parents=True, exist_ok=True)
        return _export_openptv(saved, model, method, folder, pixel_size=pixel_size)
    texts, lines = (_opencv_texts if fmt == "opencv" else _soloff_texts)(saved, model, method)
    folder.mkdir(parents=True, exist_ok=True)
    for file, text in texts.items():
        with replacing(folder / file) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return lines


# --------------------------------------------------------------------------------------
# import
# --------------------------------------------------------------------------------------

def _import_opencv(files) -> tuple[list, list]:
    cams, sizes = [], []
    for path in files:
        cam, size = opencv_yaml.loads(_read_text(path), str(path))
        cams.append(cam)
        sizes.append(size)
    return cams, sizes


def _soloff_roles(files) -> tuple[dict, Path]:
    """proPTV's files by role: ``{camera: {"x": path, "y": path}}`` and the volume file."""
    polys, volume = {}, None
    for path in map(Path, files):
        role = soloff_files.parse_name(path)
        if role is None:
            if path.name.endswith("volume.txt"):
                volume = path
                continue
            raise InputError(f"{path}: not a proPTV Soloff file (soloff_c<camera><x|y>.txt) nor {soloff_files.VOLUME_NAME}")
        if role[1] in polys.setdefault(role[0], {}):
            raise InputError(f"{path}: camera {role[0]}'s {role[1]} polynomial given twice")
        polys[role[0]][role[1]] = path
    for cam, axes in sorted(polys.items()):
        if set(axes) != {"x", "y"}:
            raise InputError(f"camera c{cam}: needs both soloff_c{cam}x.txt and soloff_c{cam}y.txt")
    if volume is None:
        raise InputError(f"import --format soloff: needs {soloff_files.VOLUME_NAME} (the calibrated volume, proPTV's "
                         "Vmin, Vmax) to start the triangulation")
    return polys, volume


def _import_soloff(files, *, image_size) -> tuple[list, list, np.ndarray]:
    polys, volume = _soloff_roles(files)
    box = soloff_files.parse_numbers(_read_text(volume), str(volume), per_line=3, lines=2)
    try:
        box = as_world_box(box)
    except InputError:
        raise DataFileError(f"{volume}: Vmin must lie below Vmax on every axis") from None
    grid = box_grid(box)
    cams = []
    for cam in sorted(polys):
        raw = np.array([soloff_files.parse_numbers(_read_text(polys[cam][a]), str(polys[cam][a]), per_line=1,
                                                   lines=19)[:, 0] for a in "xy"])
        M = fit_dlt(grid, soloff_design(grid) @ raw.T)  # the triangulation's start, from the polynomial itself
        cams.append(SoloffCamera.from_raw(raw, M, image_size=image_size or (0, 0), centre=box.mean(axis=0),
                                          scale=(box[1] - box[0]) / 2.0))
    return cams, [image_size] * len(cams) if image_size else None, box


def import_calibration(fmt: str, files, *, image_size=None, pixel_size=None) -> tuple[dict, list[str]]:
    """A calibration JSON (format ``stereocal-calibration/1``) from a peer's files, and a line per camera."""
    files = [Path(f) for f in files]
    if image_size is not None:
        image_size = as_image_size(image_size, "--image-size")
    box = None
    if fmt == "opencv":
        cams, sizes = _import_opencv(files)
    elif fmt == "soloff":
        cams, sizes, box = _import_soloff(files, image_size=image_size)
    elif fmt == "openptv":
        cams, sizes = _import_openptv(files, image_size=image_size, pixel_size=pixel_size)
    else:
        raise InputError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    names = default_camera_names(len(cams))
    out = {"format": FORMAT, "input": f"import --format {fmt}", "imported": {"format": fmt,
                                                                           "files": [str(f) for f in files]},
           "n_points": 0, "n_cameras": len(cams), "cameras": list(names), "unit": "px" if len(cams) == 1 else "world",
           "notes": [f"imported from {fmt} files; no held-out evaluation"],
           "methods": {fmt: {"calibration": {"cameras": [c.to_dict() for c in cams]}, "flags": [], "notes": []}}}
    if sizes:
        out["image_size"] = [list(s) for s in sizes]
    if box is not None:
        out["world_box"] = box.tolist()
    lines = [f"camera {n or 1}: {fmt}" + (f" ({', '.join(c.dropped)} zero: not determined)" if getattr(
        c, "dropped", ()) else "") for n, c in zip(names, cams)]
    return out, lines
