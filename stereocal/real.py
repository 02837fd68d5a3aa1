"""The study's real data sets: measured cameras published by others (``data/real/``).

Each set is a CSV of world points and their pixels in every camera (the format
of ``python -m stereocal calibrate``), with its images where the source has
them. Provenance, licences and the reference numbers their authors published
are in ``data/real/README.md``; :data:`REAL_DATA_SETS` repeats what the code needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import DataFileError
from .verdict import compare_points, format_ratio, relation
from .io import read_image, read_points_csv, study_path

__all__ = ["RealDataSet", "REAL_DATA_SETS", "REAL_METHODS", "report_frame", "bootstrap_table", "level_splits",
           "dataset_table", "diagnostics_table", "held_out_reports", "ratio_table", "split_report", "residual_views",
           "in_sample_table", "verdicts", "comparison", "held_out_mahalanobis"]


@dataclass(frozen=True)
class RealDataSet:
    """One real data set: where its files are and what its authors report."""

    key: str
    title: str
    folder: str
    csv: str
    image_size: tuple[int, int]
    images: tuple[str, ...]
    lens: str
    reference: str
    #: Where the files put the centre of the top-left pixel: 0.0 is the project's convention (OpenCV's,
    #: MyPTV's); the bailus files use 0.5, converted on the way in by :meth:`points` (data/real/README.md).
    pixel_centre: float = 0.0

    def path(self, name: str):
        return study_path("data", "real", self.folder, name)

    def points(self):
        """The point set (:class:`~stereocal.points.MultiViewPoints`), its pixels in the project's convention
        (the centre of the top-left pixel at (0, 0)): the file's, moved by ``-pixel_centre``."""
        return read_points_csv(self.path(self.csv)).in_project_convention(self.pixel_centre)

    def image(self, camera: int) -> np.ndarray:
        """Camera ``camera``'s image as a grey-level array (0-based index)."""
        if not self.images:
            raise DataFileError(f"{self.key}: this data set has no images")
        return read_image(self.path(self.images[camera]))


REAL_DATA_SETS = {
    "bailus": RealDataSet("bailus", "bailus stereo, 26 labelled corners", "bailus_shoot1", "points.csv",
                          (3000, 3000), ("left.jpg", "right.jpg"), "strong wide-angle (barrel)",
                          "the source's own Tsai calibration: mean reprojection error 2.5 px (left), 3.6 px (right)",
                          pixel_centre=0.5),
    "bailus_dense": RealDataSet("bailus_dense", "bailus stereo, every extracted corner", "bailus_shoot1",
                                "corners.csv", (3000, 3000), ("left.jpg", "right.jpg"),
                                "strong wide-angle (barrel)", "none (corners extracted by this study)",
                                pixel_centre=0.5),
    "myptv": RealDataSet("myptv", "MyPTV three-camera example", "myptv_example", "points.csv", (1280, 1024),
                         ("cam1.jpg", "cam2.jpg", "cam3.jpg"), "mild, long focal length (about 6400 px)",
                         "MyPTV's manual: static calibration error 84 um RMS for a three-level target "
                         "(not said to be this example)"),
    "heikkila": RealDataSet("heikkila", "Heikkila's single camera", "heikkila_3d", "points.csv", (768, 576), (),
                            "moderate (8.5 mm on a 6.2 mm CCD)",
                            "the toolbox's README: residuals of a good calibration have a standard deviation "
                            "under 0.2 px"),
}


def report_frame(result: dict, *, key: str = "held_out") -> pd.DataFrame:
    """One row per method of a :func:`~stereocal.report.calibration_report`: held-out statistics,
    in-sample reprojection RMS per camera (px), the orders, and why a method failed."""
    rows = []
    for name, e in result["methods"].items():
        if "error" in e:
            rows.append({"method": name, "failed": e["error"]})
            continue
        s = e[key]
        row = {"method": name, "mean": s["mean"], "median": s["median"], "rms": s["rms"], "max": s["max"],
               "n": s["n"], "failed folds": s.get("failed_folds", 0)}
        row["in-sample rms per camera (px)"] = " / ".join(f"{v:.3f}" for v in e["reprojection_rms_px"].values())
        row["orders"] = e["orders"] or ""
        row["flags"] = len(e["flags"])
        rows.append(row)
    return pd.DataFrame(rows).set_index("method")


def bootstrap_table(result: dict, *, reference: str = "linear", seed: int = 0) -> pd.DataFrame:
    """Each method's held-out RMS error relative to ``reference`` on the same points, with a 95 %
    paired-bootstrap interval over the points, the ratio's range over the fold draws and the verdict
    (:func:`~stereocal.verdict.compare_points`, the study's rule)."""
    methods = {k: e for k, e in result["methods"].items() if "error" not in e}
    ref = methods[reference]
    rows = []
    for name, e in methods.items():
        c = compare_points(_per_point(e), _per_point(ref), draws_a=_draw_rms(e), draws_b=_draw_rms(ref), seed=seed)
        rows.append({"method": name, f"rms / {reference}": c.estimate, "95% low": c.low, "95% high": c.high,
                     "draw low": c.draw_low, "draw high": c.draw_high, "verdict": c.verdict, "n": c.n})
    return pd.DataFrame(rows).set_index("method")


def _per_point(entry: dict) -> np.ndarray:
    return np.array([np.nan if x is None else x for x in entry["per_point"]], dtype=float)


def _draw_rms(entry: dict):
    return (entry.get("held_out") or {}).get("rms_by_draw")


def level_splits(points, *, axis: int = 2) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``(level, train, test)`` index arrays: each distinct value of a world coordinate held out
    in turn (e.g. the depth levels of a stepped target)."""
    values = points.world[:, axis]
    out = []
    for level in np.unique(values):
        test = np.flatnonzero(values == level)
        out.append((float(level), np.setdiff1d(np.arange(len(points)), test), test))
    return out


#: Every method of the study that runs on real data (no oracle: the truth is unknown).
REAL_METHODS = ("linear", "paper", "improved", "radial", "soloff", "openptv", "tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted")


def dataset_table(keys=None) -> pd.DataFrame:
    """The data sets: cameras, points (seen by each camera), image size, lens and published reference."""
    rows = []
    for key in keys or REAL_DATA_SETS:
        ds = REAL_DATA_SETS[key]
        pts = ds.points()
        rows.append({"data set": key, "cameras": pts.n_cameras, "points": len(pts),
                     "seen per camera": "/".join(str(n) for n in pts.seen.sum(axis=1)),
                     "image (px)": f"{ds.image_size[0]} x {ds.image_size[1]}", "lens": ds.lens,
                     "published reference": ds.reference})
    return pd.DataFrame(rows).set_index("data set")


def diagnostics_table(keys=None) -> pd.DataFrame:
    """Per data set and camera, what the linear model says: reprojection RMS, skew, principal point."""
    from .report import linear_diagnostics

    rows = []
    for key in keys or REAL_DATA_SETS:
        for d in linear_diagnostics(REAL_DATA_SETS[key].points()):
            rows.append({"data set": key, "camera": d["camera"], "points": d["n_points"],
                         "DLT rms (px)": d["rms_px"], "skew angle (deg)": d["skew_deg"],
                         "principal point u0": d["principal_point"][0], "v0": d["principal_point"][1],
                         "left-handed world": d["left_handed"]})
    return pd.DataFrame(rows).set_index(["data set", "camera"])


def held_out_reports(keys, *, methods=REAL_METHODS, folds=None, repeats=None, seed: int = 0,
                     progress: bool = False) -> dict:
    """:func:`~stereocal.report.calibration_report` of every method on each data set: the evaluation
    the calibrate command runs (by default repeated 5-fold, 10 draws; leave-one-out for small sets).

    ``folds``, ``repeats``: a number for every set, or a dict ``key -> number`` (None: the default).
    """
    import warnings

    from .report import calibration_report

    out = {}
    for key in keys:
        ds = REAL_DATA_SETS[key]
        k = folds.get(key) if isinstance(folds, dict) else folds
        r = repeats.get(key) if isinstance(repeats, dict) else repeats
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out[key] = calibration_report(ds.points(), image_size=ds.image_size, methods=methods, folds=k,
                                          repeats=r, seed=seed, source=key)
        if progress:
            print(f"{key}: {out[key]['evaluation']['scheme']} done", flush=True)
    return out


def ratio_table(reports: dict, *, reference: str = "linear", seed: int = 0) -> pd.DataFrame:
    """Long table: per data set and method, the held-out RMS (its unit), and the ratio to
    ``reference`` with its 95 % paired-bootstrap interval, its range over the fold draws and its verdict."""
    frames = []
    for key, result in reports.items():
        stats = report_frame(result)
        ratios = bootstrap_table(result, reference=reference, seed=seed)
        t = ratios.join(stats[["rms", "n"]].rename(columns={"n": "n_points"}))
        t["unit"] = "px" if result["unit"] == "px" else "mm"
        frames.append(t.reset_index().assign(**{"data set": key}))
    cols = ["data set", "method", "rms", "unit", f"rms / {reference}", "95% low", "95% high", "draw low", "draw high",
            "verdict", "n_points"]
    return pd.concat(frames, ignore_index=True)[cols]


def split_report(key: str, train, test, *, methods=REAL_METHODS) -> pd.DataFrame:
    """Every method calibrated on ``train`` (indices) and judged on the ``test`` points of a set."""
    import warnings

    from .report import calibration_report

    ds = REAL_DATA_SETS[key]
    pts = ds.points()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = calibration_report(pts.subset(train), image_size=ds.image_size, methods=methods,
                                    test=pts.subset(test), source=key)
    table = report_frame(result, key="test")
    table["outside calibrated region"] = [result["methods"][m].get("test", {}).get("outside_calibrated_region", 0)
                                          for m in table.index]
    return table


def residual_views(key: str, methods=("linear", "paper"), *, points=None) -> list:
    """In-sample residuals of each method on each camera of a set, for
    :func:`~stereocal.plots.plot_image_residuals`: ``(camera, image, pixels, {method: residuals})``.

    Residuals are observed minus predicted pixels; for the paper's method in
    the corrected image (:func:`~stereocal.evaluation.reprojection_residuals`).
    """
    import warnings

    from .evaluation import reprojection_residuals
    from .methods import fit_method

    ds = REAL_DATA_SETS[key]
    pts = points if points is not None else ds.points()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        models = {m: fit_method(m, pts, image_size=ds.image_size) for m in methods}
    views = []
    for c in range(pts.n_cameras):
        world, uv = pts.view(c)
        views.append((pts.names[c] or "1", ds.image(c) if ds.images else ds.image_size, uv,
                      {m: reprojection_residuals(models[m].cameras[c], world, uv) for m in methods}))
    return views


def comparison(table: pd.DataFrame, method: str, reference: str) -> str:
    """``"paper worse than linear (RMS ratio 1.08, 95% interval 1.02-1.13)"`` from a
    :func:`bootstrap_table` against ``reference``, worded by the study's verdict rule
    (:mod:`stereocal.verdict`): "better" or "worse" only when the interval excludes 1."""
    r = table.loc[method]
    return (f"{method} {relation(r['verdict'])} {reference} (RMS ratio "
            f"{format_ratio(r.iloc[0], r['95% low'], r['95% high'])})")


def verdicts(reports: dict, methods=("paper", "improved")) -> list[str]:
    """One Markdown line per data set: each of ``methods`` (fixed in advance, not picked by its
    result) and OpenCV against the linear model, and each of ``methods`` against OpenCV."""
    lines = []
    for key, result in reports.items():
        vs_linear = bootstrap_table(result, reference="linear")
        vs_opencv = bootstrap_table(result, reference="opencv")
        stats = report_frame(result)
        unit = "px" if result["unit"] == "px" else "mm"
        parts = [comparison(vs_linear, m, "linear") for m in (*methods, "opencv")]
        parts += [comparison(vs_opencv, m, "opencv") for m in methods]
        lines.append(f"- **{key}** (linear held-out RMS {stats.loc['linear', 'rms']:.3g} {unit}): " + "; ".join(parts)
                     + ".")
    return lines


def in_sample_table(keys, *, methods=REAL_METHODS) -> pd.DataFrame:
    """Every method fitted on all the points of each data set (the calibration a user keeps): its
    in-sample reprojection RMS per camera (px, observed image), its orders and how many of the calibrate
    command's flags it raises (:func:`~stereocal.report.calibration_report` with the points as their own
    test set, so that nothing is cross-validated)."""
    import warnings

    from .report import calibration_report

    frames = {}
    for key in keys:
        ds = REAL_DATA_SETS[key]
        pts = ds.points()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = calibration_report(pts, image_size=ds.image_size, methods=methods, test=pts, source=key)
        frames[key] = report_frame(result, key="test")[["in-sample rms per camera (px)", "orders", "flags"]]
    return pd.concat(frames, names=["data set"])


def held_out_mahalanobis(key: str, method: str, *, folds: int = 5, seed: int = 0) -> np.ndarray:
    """Each point's held-out 3-D error measured against its propagated covariance: the squared
    Mahalanobis distance (:mod:`stereocal.uncertainty`), one draw of ``folds`` folds, the pixel noise
    of each fold's cameras estimated from its training residuals. If the noise model were right these
    would follow the chi-square distribution with 3 degrees of freedom."""
    import warnings

    from .evaluation import held_out_errors
    from .methods import method_fitter
    from .uncertainty import point_covariances, rig_uncertainties

    ds = REAL_DATA_SETS[key]
    pts = ds.points()

    def covariance(model, train, held):
        return point_covariances(model, rig_uncertainties(model, train), held.pixels)[1]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = held_out_errors(method_fitter(method, image_size=ds.image_size), pts, folds=folds, repeats=1,
                                 seed=seed, covariance=covariance)
    d2 = result.mahalanobis[0]
    return d2[np.isfinite(d2)]
