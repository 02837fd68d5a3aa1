"""The printed numbers against the study's synthetic scene.

Some of the paper's numbers can only be judged against what a calibration of
the same kind produces: how far from 90 deg a DLT's image axes land
(:func:`dlt_skew_reference`), what mean signed error a least-squares DLT leaves
and where (:func:`least_squares_bias`), where the printed M put the calibration
block (:func:`block_projection`), and how the study's rig
(:func:`stereocal.scene.paper_rig`) compares with the printed M
(:func:`rig_comparison`). All of them run on a :class:`stereocal.scene.Scenario`
(the default one unless given), so they are seeded and repeatable.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..camera import project
from ..correction import central_points
from ..evaluation import error_statistics, rotation_angle_deg
from ..linear import decompose_projection, fit_dlt
from ..scene import Scenario, cube_points, generate, paper_rig
from ..triangulation import triangulate
from ..validation import as_matrix
from .matrices import closed_form_intrinsics, plausible_m13, rotation_consistency
from .transcription import CAMERAS, printed_matrix

__all__ = ["dlt_skew_reference", "least_squares_bias", "block_projection", "block_reprojection_table",
           "rig_comparison"]


def _centre(scenario: Scenario) -> tuple[float, float]:
    return scenario.image_size[0] / 2.0, scenario.image_size[1] / 2.0


def dlt_skew_reference(scenario: Scenario | None = None, *, n_central: int = 21) -> pd.DataFrame:
    """Angle between r1 and r2 of the closed-form R of the study's own DLT fits.

    A DLT (eq. 5) has 11 free parameters, one more than a zero-skew camera, so
    a fitted M is never exactly a camera: on the study's synthetic rig
    (distorted, noisy pixels), this is how far from 90 deg it lands, fitted on
    all calibration points and on the ``n_central`` central ones (the paper's
    21 by default, or more until the DLT is well conditioned,
    :func:`stereocal.correction.central_points`). The yardstick for the printed
    M's angles.
    """
    scenario = scenario or Scenario()
    cal = generate(scenario).calibration
    rows = []
    for cam, image in (("left", cal.left), ("right", cal.right)):
        for fit, idx in (("all calibration points", np.arange(len(cal))),
                         ("central points", central_points(image, n_central, _centre(scenario), cal.world))):
            M = fit_dlt(cal.world[idx], image[idx], formulation="m34")
            rows.append({"camera": cam, "fitted on": fit, "points": len(idx),
                         "angle_r1_r2_deg": rotation_consistency(M)["angle_r1_r2_deg"]})
    return pd.DataFrame(rows)


def least_squares_bias(scenario: Scenario | None = None, *, n_central: int = 21) -> pd.DataFrame:
    """What mean signed 3-D error does a least-squares DLT leave, and where?

    On the study's synthetic rig (:func:`stereocal.scene.generate`), the paper's
    DLT (eq. 5, ``m34 = 1``) is fitted on (a) all calibration points and (b)
    the ``n_central`` points nearest the image centre (Section 4, step 1: 21),
    and the points are triangulated (eq. 9) from both fits: evaluated on the
    calibration points and on the separate test points. As in
    :func:`stereocal.correction.central_points`, the central set grows beyond
    ``n_central`` until the DLT is well conditioned (the nearest points may lie
    on one face of the block). A least-squares fit leaves almost
    no mean signed error on the points it was fitted to; a systematic offset
    like the paper's linear 1.87 mm appears only away from them.

    Returns
    -------
    pandas.DataFrame
        ``fitted on``, ``evaluated on``, ``n``, ``mean_X/Y/Z`` and ``mean_signed``
        (over all coordinates), ``mean_distance``, ``min_signed``, ``max_signed`` (mm).
    """
    scenario = scenario or Scenario()
    data = generate(scenario)
    cal, test = data.calibration, data.test
    fits = {"all calibration points": (np.arange(len(cal)), np.arange(len(cal))),
            "central points": (central_points(cal.left, n_central, _centre(scenario), cal.world),
                               central_points(cal.right, n_central, _centre(scenario), cal.world))}
    rows = []
    for fit_name, (il, ir) in fits.items():
        Ml = fit_dlt(cal.world[il], cal.left[il], formulation="m34")
        Mr = fit_dlt(cal.world[ir], cal.right[ir], formulation="m34")
        for ev_name, pts in (("calibration points", cal), ("test points", test)):
            estimated = triangulate([Ml, Mr], [pts.left, pts.right])
            stats = error_statistics(estimated, pts.world)
            e = estimated - pts.world
            rows.append({"fitted on": fit_name, "fit points (left, right)": f"{len(il)}, {len(ir)}",
                         "evaluated on": ev_name, "n": len(pts),
                         "mean_X": stats["mean_X"], "mean_Y": stats["mean_Y"], "mean_Z": stats["mean_Z"],
                         "mean_signed": e.mean(), "mean_distance": stats["mean_dist"],
                         "min_signed": e.min(), "max_signed": e.max()})
    return pd.DataFrame(rows)


def block_projection(M, scenario: Scenario | None = None) -> dict:
    """The synthetic calibration block's points projected by one M (eq. 4).

    The block is :func:`stereocal.scene.cube_points` with the scenario's size
    and spacing (the paper gives neither). Returns ``world`` (N, 3), ``uv``
    (N, 2), ``depth`` (N,) = ``(m3.X + m34)/|m3|`` in mm and ``inside`` (N,),
    true for points in front of the camera and inside the scenario's image.
    """
    scenario = scenario or Scenario()
    M = as_matrix(M, "M", (3, 4))
    world, _ = cube_points(scenario.cube_size, scenario.spacing)
    uv = project(M, world)
    depth = (world @ M[2, :3] + M[2, 3]) / np.linalg.norm(M[2, :3])
    w, h = scenario.image_size
    inside = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= w - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= h - 1)
    return {"world": world, "uv": uv, "depth": depth, "inside": inside}


def block_reprojection_table(values: pd.DataFrame, scenario: Scenario | None = None,
                             readings: dict | None = None) -> pd.DataFrame:
    """Do the printed M put the block inside the image? One row per reading.

    ``readings`` maps a label to ``(camera, {entry: value})``; by default M_l as
    printed, M_l with :func:`~stereocal.audit.matrices.plausible_m13`, and M_r
    as printed. Columns: points, in front, inside the image (count and share),
    the pixel of the world origin (the block's corner, ``(m14/m34, m24/m34)``),
    the pixel extent and size, and the depth range (mm). Two cameras of one
    model at the same distance should see the block at about the same size.
    """
    scenario = scenario or Scenario()
    if readings is None:
        m13 = plausible_m13(values)
        readings = {"M_l as printed": ("left", {}), f"M_l, m13 = {m13:.1f}": ("left", {"m13": m13}),
                    "M_r as printed": ("right", {})}
    rows = []
    for label, (cam, repl) in readings.items():
        M = printed_matrix(values, cam, replace=repl)
        p = block_projection(M, scenario)
        uv = p["uv"]
        rows.append({"reading": label, "points": len(uv), "in_front": int((p["depth"] > 0).sum()),
                     "inside": int(p["inside"].sum()), "inside_share": p["inside"].mean(),
                     "origin_u": M[0, 3] / M[2, 3], "origin_v": M[1, 3] / M[2, 3],
                     "u_min": uv[:, 0].min(), "u_max": uv[:, 0].max(),
                     "v_min": uv[:, 1].min(), "v_max": uv[:, 1].max(),
                     "width_px": np.ptp(uv[:, 0]), "height_px": np.ptp(uv[:, 1]),
                     "depth_min_mm": p["depth"].min(), "depth_max_mm": p["depth"].max()})
    table = pd.DataFrame(rows)
    table.attrs["image_size"] = tuple(scenario.image_size)
    return table


def rig_comparison(values: pd.DataFrame, *, m13=None) -> pd.DataFrame:
    """The study's synthetic rig (:func:`stereocal.scene.paper_rig`) against the printed M.

    For each camera: the rotation angle between the rig's R and the rotation of
    the RQ decomposition of the printed M (M_l with ``m13``,
    :func:`~stereocal.audit.matrices.plausible_m13` by default; RQ's R does not
    depend on row 1 of M), the distance between the camera centres (mm), and
    the rig's and the closed-form focal lengths (px).
    """
    m13 = plausible_m13(values) if m13 is None else m13
    rows = []
    for cam, rig in zip(CAMERAS, paper_rig()):
        readings = [("as printed", None)] + ([(f"m13 = {m13:.1f}", {"m13": m13})] if cam == "left" else [])
        for label, repl in readings:
            M = printed_matrix(values, cam, replace=repl)
            rq = decompose_projection(M, method="rq")
            cf = closed_form_intrinsics(M)
            rows.append({"camera": cam, "M": label, "rotation_deg": rotation_angle_deg(rig.R, rq.R),
                         "centre_distance_mm": float(np.linalg.norm(rig.center - rq.center)),
                         "rig_alpha_x": rig.intrinsics.fx, "M_alpha_x": cf["alpha_x"],
                         "rig_alpha_y": rig.intrinsics.fy, "M_alpha_y": cf["alpha_y"]})
    return pd.DataFrame(rows)
