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
from .evaluation import paired_bootstrap
from .io import read_image, read_points_csv, study_path

__all__ = ["RealDataSet", "REAL_DATA_SETS", "report_frame", "bootstrap_table", "level_splits"]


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

    def path(self, name: str):
        return study_path("data", "real", self.folder, name)

    def points(self):
        """The point set (:class:`~stereocal.points.MultiViewPoints`)."""
        return read_points_csv(self.path(self.csv))

    def image(self, camera: int) -> np.ndarray:
        """Camera ``camera``'s image as a grey-level array (0-based index)."""
        if not self.images:
            raise DataFileError(f"{self.key}: this data set has no images")
        return read_image(self.path(self.images[camera]))


REAL_DATA_SETS = {
    "bailus": RealDataSet("bailus", "bailus stereo, 26 labelled corners", "bailus_shoot1", "points.csv",
                          (3000, 3000), ("left.jpg", "right.jpg"), "strong wide-angle (barrel)",
                          "the source's own Tsai calibration: mean reprojection error 2.5 px (left), 3.6 px (right)"),
    "bailus_dense": RealDataSet("bailus_dense", "bailus stereo, every extracted corner", "bailus_shoot1",
                                "corners.csv", (3000, 3000), ("left.jpg", "right.jpg"),
                                "strong wide-angle (barrel)", "none (corners extracted by this study)"),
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
        row.update({f"in-sample rms {c} (px)": v for c, v in e["reprojection_rms_px"].items()})
        row["orders"] = e["orders"] or ""
        row["flags"] = len(e["flags"])
        rows.append(row)
    return pd.DataFrame(rows).set_index("method")


def bootstrap_table(result: dict, *, reference: str = "linear", n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Each method's held-out RMS error relative to ``reference`` on the same points, with a
    95 % paired-bootstrap interval (:func:`~stereocal.evaluation.paired_bootstrap`)."""
    methods = {k: e for k, e in result["methods"].items() if "error" not in e}
    ref = np.array([np.nan if x is None else x for x in methods[reference]["per_point"]])
    rows = []
    for name, e in methods.items():
        d = np.array([np.nan if x is None else x for x in e["per_point"]])
        b = paired_bootstrap(d, ref, n_boot=n_boot, seed=seed)
        rows.append({"method": name, f"rms / {reference}": b["ratio"], "95% low": b["low"], "95% high": b["high"],
                     "n": b["n"]})
    return pd.DataFrame(rows).set_index("method")


def level_splits(points, *, axis: int = 2) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``(level, train, test)`` index arrays: each distinct value of a world coordinate held out
    in turn (e.g. the depth levels of a stepped target)."""
    values = points.world[:, axis]
    out = []
    for level in np.unique(values):
        test = np.flatnonzero(values == level)
        out.append((float(level), np.setdiff1d(np.arange(len(points)), test), test))
    return out
