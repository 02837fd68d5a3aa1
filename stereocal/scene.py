"""A synthetic stereo rig and calibration block that reproduce the paper's setup.

The paper (Section 4) photographs a "standard block", a cube whose three adjacent
edges are the world axes, with two cameras of the same model about 430 mm away.
Everything the printed numbers tell about that rig is used here:

* intrinsics ``alpha_x, alpha_y, u0, v0`` of each camera as printed (step 3);
* viewing direction ``r3 = m3 / |m3|`` from the printed third rows of ``M_l`` and
  ``M_r`` (these rows are clean in the extracted text);
* ``r1`` from the printed first rows, ``r1 ~ m1 - u0 m3`` (Ma & Zhang's formula),
  made orthogonal to ``r3`` by Gram-Schmidt, and ``r2 = r3 x r1``; the printed
  rows are not exactly consistent with the printed intrinsics (see appendix A1),
  so only their direction is used;
* translation ``t`` from the printed fourth column with the same formula
  (``tz = m34/|m3|``, about 427 mm: the working distance);
* an image of 3026 x 2166 pixels: twice the mean printed principal point.

``rig="audited"`` (a :class:`Scenario` field) builds the rig from the values the
audit of appendix A1 infers instead: ``m13`` of ``M_l`` such that the closed form
of ref. [9] returns the printed ``u0`` (about -2088; the printed -197.312 repeats
``m23``), and focal lengths ``sqrt(alpha^2 - c^2)`` (the printed ``alpha`` read as
row norms ``|m_i|`` of ``M``). The default stays ``"printed"``: those are the only
values the paper states; appendix A1 measures how little the choice changes.

The lens (radial and tangential distortion) and the pixel noise are not in the
paper; they are parameters of :class:`Scenario`, with defaults chosen so that the
linear model's 3-D error lands near the paper's 1.87 mm (notebook 01).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .camera import Camera, Distortion, Intrinsics
from .errors import InputError
from .points import MultiViewPoints

__all__ = [
    "PAPER_M_LEFT", "PAPER_M_RIGHT", "PAPER_INTRINSICS_LEFT", "PAPER_INTRINSICS_RIGHT",
    "PAPER_IMAGE_SIZE", "RIG_READINGS", "paper_rig", "cube_points", "visible_mask", "Scenario",
    "SyntheticStereo", "generate", "write_scenario", "describe_rig", "observe_points",
]

# Section 4, step 3, as extracted (m13 of M_l is doubtful: it repeats m23).
PAPER_M_LEFT = np.array([
    [2877.773, 608.349, -197.312, 664759.257],
    [-301.740, 3427.544, -197.312, 517997.910],
    [0.780, 0.412, 0.472, 427.447],
])
PAPER_M_RIGHT = np.array([
    [3377.463, 636.513, -1026.605, 625891.060],
    [-182.061, 3398.451, -72.017, 502113.226],
    [0.598, 0.366, 0.714, 428.762],
])
PAPER_INTRINSICS_LEFT = Intrinsics(fx=3607.945, fy=3446.453, cx=1508.554, cy=1083.331)
PAPER_INTRINSICS_RIGHT = Intrinsics(fx=3586.967, fy=3404.480, cx=1518.230, cy=1082.270)
PAPER_IMAGE_SIZE = (3026, 2166)

# Default lens of the study; see notebook 01 for how it was chosen.
# A strong barrel lens with some decentring: it is what it takes for the linear
# model's mean 3-D error to reach the paper's 1.87 mm (a typical lens of this
# focal length, about a fifth of it, gives 0.4 mm).
DEFAULT_DISTORTION_LEFT = Distortion(k1=-1.0, k2=0.5, p1=2e-3, p2=-1.5e-3, k3=0.0)
DEFAULT_DISTORTION_RIGHT = Distortion(k1=-0.9, k2=0.4, p1=-1.5e-3, p2=2.5e-3, k3=0.0)


def _pose_from_printed(M: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation closest to a printed M, given printed intrinsics."""
    m1, m3 = M[0, :3], M[2, :3]
    r3 = m3 / np.linalg.norm(m3)
    r1 = m1 / np.linalg.norm(m3) - intr.cx * r3
    r1 -= (r1 @ r3) * r3
    r1 /= np.linalg.norm(r1)
    r2 = np.cross(r3, r1)
    R = np.vstack([r1, r2, r3])
    rho = 1.0 / np.linalg.norm(m3)
    t = np.array([
        rho * (M[0, 3] - intr.cx * M[2, 3]) / intr.fx,
        rho * (M[1, 3] - intr.cy * M[2, 3]) / intr.fy,
        rho * M[2, 3],
    ])
    return R, t


RIG_READINGS = ("printed", "audited")


def _audited(M: np.ndarray, intr: Intrinsics, *, fix_m13: bool) -> tuple[np.ndarray, Intrinsics]:
    """The audit's reading of one printed camera (appendix A1, parts 2 and 4).

    ``m13`` solves ``u0 = m1 . m3 / |m3|^2`` (ref. [9]) for the printed ``u0``; the focal
    lengths are ``sqrt(alpha^2 - c^2)``, the printed ``alpha`` read as ``|m_i|`` of an ``M``
    scaled to ``|m_3| = 1`` (eq. 4: ``|m_1|^2 = alpha_x^2 + u0^2``).
    """
    M = M.copy()
    if fix_m13:
        m3 = M[2, :3]
        M[0, 2] = (intr.cx * (m3 @ m3) - M[0, 0] * m3[0] - M[0, 1] * m3[1]) / m3[2]
    focal = Intrinsics(fx=float(np.sqrt(intr.fx ** 2 - intr.cx ** 2)), fy=float(np.sqrt(intr.fy ** 2 - intr.cy ** 2)),
                       cx=intr.cx, cy=intr.cy)
    return M, focal


def paper_rig(distortion_left: Distortion = DEFAULT_DISTORTION_LEFT,
              distortion_right: Distortion = DEFAULT_DISTORTION_RIGHT,
              image_size: tuple[int, int] = PAPER_IMAGE_SIZE, *, reading: str = "printed") -> tuple[Camera, Camera]:
    """The left and right cameras of the paper's rig (see the module docstring).

    ``reading`` is ``"printed"`` (the paper's values as printed) or ``"audited"`` (the
    corrected ``m13`` of ``M_l`` and the focal lengths the audit infers).
    """
    if reading not in RIG_READINGS:
        raise InputError(f"paper_rig: reading must be one of {RIG_READINGS}, got {reading!r}")
    cams = []
    for M, intr, dist in ((PAPER_M_LEFT, PAPER_INTRINSICS_LEFT, distortion_left),
                          (PAPER_M_RIGHT, PAPER_INTRINSICS_RIGHT, distortion_right)):
        if reading == "audited":
            M, intr = _audited(M, intr, fix_m13=M is PAPER_M_LEFT)
        R, t = _pose_from_printed(M, intr)
        cams.append(Camera(intr, R, t, dist, tuple(image_size)))
    return cams[0], cams[1]


def cube_points(size: float, spacing: float, *, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Feature points on the three faces of the block that meet at the world origin.

    The block is ``[0, size]^3``; its faces ``X = 0``, ``Y = 0`` and ``Z = 0`` carry a
    square grid of the given spacing, starting ``offset`` from the edges (use half
    the spacing for a test grid that interleaves the calibration grid). Points on
    an edge shared by two faces appear once.

    Returns
    -------
    points : ndarray, shape (N, 3)
    normals : ndarray, shape (N, 3)
        Outward normal of the face each point lies on (``-e_x``, ``-e_y`` or ``-e_z``;
        for an edge point, the first face that holds it).
    """
    if not (size > 0 and spacing > 0 and 0 <= offset < size):
        raise InputError(f"cube_points: need size > 0, spacing > 0, 0 <= offset < size; got "
                         f"size={size}, spacing={spacing}, offset={offset}")
    ticks = np.arange(offset, size + 1e-9 * size, spacing)
    a, b = np.meshgrid(ticks, ticks, indexing="ij")
    a, b = a.ravel(), b.ravel()
    zero = np.zeros_like(a)
    faces = [np.column_stack([zero, a, b]), np.column_stack([a, zero, b]), np.column_stack([a, b, zero])]
    pts = np.vstack(faces)
    normals = np.repeat(-np.eye(3), len(a), axis=0)
    _, keep = np.unique(np.round(pts, 9), axis=0, return_index=True)
    keep = np.sort(keep)
    return pts[keep], normals[keep]


def visible_mask(camera: Camera, points: np.ndarray, normals: np.ndarray, *,
                 margin: float = 0.0) -> np.ndarray:
    """Points in front of the camera, on a face turned toward it, and inside the image."""
    in_front = camera.depth(points) > 0
    facing = np.einsum("ij,ij->i", camera.center - points, normals) > 0
    uv = camera.project(points)
    w, h = camera.image_size
    inside = ((uv[:, 0] >= margin) & (uv[:, 0] <= w - 1 - margin)
              & (uv[:, 1] >= margin) & (uv[:, 1] <= h - 1 - margin))
    return in_front & facing & inside


@dataclass(frozen=True)
class Scenario:
    """Everything that defines one synthetic stereo experiment; frozen, seeded.

    Lengths in millimetres, noise in pixels.
    """

    seed: int = 2008
    cube_size: float = 200.0
    spacing: float = 12.5
    noise_sigma: float = 0.3
    distortion_left: Distortion = DEFAULT_DISTORTION_LEFT
    distortion_right: Distortion = DEFAULT_DISTORTION_RIGHT
    image_size: tuple[int, int] = PAPER_IMAGE_SIZE
    n_test: int = 21
    margin: float = 5.0
    rig: str = "printed"

    def with_(self, **changes) -> "Scenario":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["distortion_left"] = dict(zip(("k1", "k2", "p1", "p2", "k3"), self.distortion_left.as_opencv().tolist()))
        d["distortion_right"] = dict(zip(("k1", "k2", "p1", "p2", "k3"), self.distortion_right.as_opencv().tolist()))
        d["image_size"] = list(self.image_size)
        return d


@dataclass(frozen=True, eq=False)
class SyntheticStereo:
    """A generated experiment: the true cameras, calibration and test points.

    ``calibration`` and ``test`` hold noisy observations; ``calibration_true`` and
    ``test_true`` the same points' noise-free (but distorted) pixels.
    """

    scenario: Scenario
    left: Camera
    right: Camera
    calibration: MultiViewPoints
    test: MultiViewPoints
    calibration_true: MultiViewPoints
    test_true: MultiViewPoints


def generate(scenario: Scenario = Scenario()) -> SyntheticStereo:
    """Generate the scenario's points, with noise drawn from ``scenario.seed``.

    Calibration points are the block's face grid; test points are the grid offset
    by half a spacing (so never calibration points), of which ``n_test`` are drawn
    among those both cameras see (``n_test = 0`` keeps them all).
    """
    rng = np.random.default_rng(scenario.seed)
    left, right = paper_rig(scenario.distortion_left, scenario.distortion_right, scenario.image_size,
                            reading=scenario.rig)

    def observe(offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pts, normals = cube_points(scenario.cube_size, scenario.spacing, offset=offset)
        both = (visible_mask(left, pts, normals, margin=scenario.margin)
                & visible_mask(right, pts, normals, margin=scenario.margin))
        pts = pts[both]
        return pts, left.project(pts), right.project(pts)

    calib_w, calib_l, calib_r = observe(0.0)
    test_w, test_l, test_r = observe(0.5 * scenario.spacing)
    if scenario.n_test:
        if scenario.n_test > len(test_w):
            raise InputError(f"n_test: only {len(test_w)} test points are visible, asked for {scenario.n_test}")
        pick = np.sort(rng.choice(len(test_w), size=scenario.n_test, replace=False))
        test_w, test_l, test_r = test_w[pick], test_l[pick], test_r[pick]

    def noisy(uv: np.ndarray) -> np.ndarray:
        return uv + rng.normal(0.0, scenario.noise_sigma, size=uv.shape)

    calibration_true = MultiViewPoints(calib_w, calib_l, calib_r)
    test_true = MultiViewPoints(test_w, test_l, test_r)
    calibration = MultiViewPoints(calib_w, noisy(calib_l), noisy(calib_r))
    test = MultiViewPoints(test_w, noisy(test_l), noisy(test_r))
    return SyntheticStereo(scenario, left, right, calibration, test, calibration_true, test_true)


def observe_points(left: Camera, right: Camera, world, noise_sigma: float,
                   rng: np.random.Generator) -> tuple[MultiViewPoints, MultiViewPoints]:
    """Project world points with both cameras; return (noisy, noise-free) point sets.

    Visibility is not checked: the caller chooses points both cameras see.
    """
    world = np.asarray(world, dtype=float)
    true = MultiViewPoints(world, left.project(world), right.project(world))
    noisy = MultiViewPoints(world, true.left + rng.normal(0.0, noise_sigma, true.left.shape),
                         true.right + rng.normal(0.0, noise_sigma, true.right.shape))
    return noisy, true


def write_scenario(data: SyntheticStereo, folder, *, stem: str = "scenario") -> list:
    """Write a generated scenario to ``folder``: two CSVs and the true cameras.

    ``{stem}_calibration.csv`` and ``{stem}_test.csv`` have the columns
    ``X,Y,Z,uL,vL,uR,vR`` (noisy pixels, what a user would measure) followed by
    ``uL_true,vL_true,uR_true,vR_true`` (the noise-free distorted pixels);
    ``{stem}_cameras.json`` holds the true cameras and the scenario's parameters.
    Returns the paths written.
    """
    from pathlib import Path

    from .io import write_cameras_json, write_points_csv

    folder = Path(folder)
    paths = []
    for name, noisy, true in (("calibration", data.calibration, data.calibration_true),
                              ("test", data.test, data.test_true)):
        path = folder / f"{stem}_{name}.csv"
        extra = {"uL_true": true.left[:, 0], "vL_true": true.left[:, 1],
                 "uR_true": true.right[:, 0], "vR_true": true.right[:, 1]}
        write_points_csv(path, noisy, extra)
        paths.append(path)
    path = folder / f"{stem}_cameras.json"
    write_cameras_json(path, {"left": data.left, "right": data.right},
                       extra={"scenario": data.scenario.to_dict(), "units": {"world": "mm", "image": "px"}})
    paths.append(path)
    return paths


def describe_rig(left: Camera, right: Camera):
    """A table of the two cameras: intrinsics, distance, baseline and lens (for notebooks)."""
    import pandas as pd

    rows = {}
    for name, cam in (("left", left), ("right", right)):
        i, d = cam.intrinsics, cam.distortion
        rows[name] = {"alpha_x (px)": i.fx, "alpha_y (px)": i.fy, "u0 (px)": i.cx, "v0 (px)": i.cy,
                      "distance to origin (mm)": float(np.linalg.norm(cam.center)),
                      "k1": d.k1, "k2": d.k2, "p1": d.p1, "p2": d.p2, "k3": d.k3}
    table = pd.DataFrame(rows)
    baseline = float(np.linalg.norm(left.center - right.center))
    angle = float(np.degrees(np.arccos(np.clip(left.R[2] @ right.R[2], -1, 1))))
    return table, {"baseline (mm)": baseline, "angle between optical axes (deg)": angle}
