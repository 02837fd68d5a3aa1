"""The Soloff volume polynomial: a camera as a polynomial map from world to image.

Soloff, Adrian & Liu (1997), *Distortion compensation for generalized stereoscopic
particle image velocimetry*, Meas. Sci. Technol. 8, 1441-1454, model each camera
by one polynomial per image axis in the world coordinates, with no pinhole and
no lens model: cubic in ``X`` and ``Y`` and quadratic in ``Z`` (the depth
direction of a target traversed in ``Z``), 19 terms. The term order is
proPTV's (Barta et al., ``code/preProcessing/7_calibration/calibration_functions.py``
and ``code/main/functions/soloff.py``, function ``F``)::

    a0 + a1 X + a2 Y + a3 Z + a4 X^2 + a5 Y^2 + a6 XY + a7 XZ + a8 YZ
       + a9 X^3 + a10 Y^3 + a11 X^2Y + a12 XY^2 + a13 XYZ + a14 X^2Z + a15 Y^2Z
       + a16 Z^2 + a17 XZ^2 + a18 YZ^2

(:data:`TERM_NAMES`). The coefficients are linear in the pixels, so a camera is
fitted by linear least squares (proPTV minimises the same residual with scipy's
``least_squares``). A 3-D point is the point whose projections match its pixels
in every camera that sees it, found by Gauss-Newton (proPTV's
``NewtonSoloff_Triangulation``, which starts from the centre of the volume and
takes three steps; here it starts from the linear triangulation of the DLT and
iterates to convergence).

Conditioning and frames. The fit is made in a world frame centred on the
calibration points and scaled per axis by their RMS spread
(:class:`SoloffCamera` keeps that frame), where the 19 columns of the design
matrix are of order one. The polynomial space is closed under translation and
scaling of each axis (every term's lower terms are terms), so the fitted map
does not depend on where the world origin is or on the unit, and
:meth:`SoloffCamera.raw_coefficients` maps it back exactly to the caller's
frame (proPTV's file layout).

Terms the target does not determine. On points that lie on a few planes some
terms are linear combinations of others: on three faces ``X = 0``, ``Y = 0``,
``Z = 0`` of a cube ``XYZ`` vanishes (rank 18); on two faces ``X = 0`` and
``Z = 0`` (bailus's and Heikkila's targets) ``XZ`` and its multiples ``X^2Z``,
``XYZ``, ``XZ^2`` do (rank 15). :func:`determined_terms` finds them by a rank
test on the scaled design matrix (unit-norm columns, singular values below
:data:`RANK_TOL` times the largest count as zero) and drops, among the terms no
kept term lies above, the highest-degree dependent ones first; the kept set is
then closed under taking lower terms, so a dropped term's coefficient is zero in
every frame. The fit is exact on the target's surfaces and says nothing about
the dropped terms off them: the camera's :attr:`~SoloffCamera.warnings` name
them, and the calibration report flags them.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from ..errors import ConvergenceError, DegenerateConfigurationError, InputError
from ..linear import fit_dlt
from ..triangulation import triangulate
from ..validation import as_matrix, as_points
from .common import calibration_points, image_size_field, number_field, reprojection_rms, require_fields

__all__ = ["TERMS", "TERM_NAMES", "RANK_TOL", "MIN_SOLOFF_POINTS", "SoloffCamera", "fit_soloff_camera",
           "soloff_design", "determined_terms", "substitute", "reconstruct_soloff"]

#: Exponents ``(i, j, k)`` of ``X^i Y^j Z^k`` of the 19 terms, in proPTV's order.
TERMS = ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (2, 0, 0), (0, 2, 0), (1, 1, 0), (1, 0, 1), (0, 1, 1),
         (3, 0, 0), (0, 3, 0), (2, 1, 0), (1, 2, 0), (1, 1, 1), (2, 0, 1), (0, 2, 1), (0, 0, 2), (1, 0, 2),
         (0, 1, 2))
_E = np.array(TERMS)


def _name(e) -> str:
    parts = [f"{a}{'^' + str(p) if p > 1 else ''}" for a, p in zip("XYZ", e) if p]
    return "".join(parts) or "1"


#: ``"1", "X", ..., "YZ^2"``: the terms' names, in proPTV's order.
TERM_NAMES = tuple(_name(e) for e in TERMS)
#: Relative tolerance of the rank test: a singular value of the scaled design matrix (unit-norm
#: columns) below this times the largest counts as zero. Exact target coordinates make the
#: dependent combinations vanish to round-off (below 1e-15 on the study's sets, and below 1e-10 with
#: the world translated by 1e5 of its extent), while the smallest kept singular value of every real
#: set and of the scenario is above 5e-2. A third depth plane ``d`` (relative to the spacing of the
#: other two) gives a singular value of about ``0.6 d``: a depth closer than about 2e-6 of the
#: spacing, below what a target's coordinates are known to, counts as no depth (its terms are dropped).
RANK_TOL = 1e-6
#: Fewest calibration points of a camera (one more than the terms).
MIN_SOLOFF_POINTS = len(TERMS) + 1
#: Gauss-Newton: most iterations, and the step (relative to the world frame's scale) taken as converged.
_MAX_ITERATIONS = 50
_STEP_TOL = 1e-12


def _powers(x: np.ndarray) -> np.ndarray:
    """``x^0 .. x^3`` of each coordinate: shape ``(4, N, 3)``."""
    return np.stack([np.ones_like(x), x, x * x, x * x * x])


def soloff_design(xyz) -> np.ndarray:
    """The ``(N, 19)`` design matrix: every term of :data:`TERMS` at every point."""
    p = _powers(np.asarray(xyz, dtype=float))
    return p[_E[:, 0], :, 0].T * p[_E[:, 1], :, 1].T * p[_E[:, 2], :, 2].T


def _design_gradient(xyz: np.ndarray) -> np.ndarray:
    """``d term / d (x, y, z)`` of every term at every point: shape ``(N, 19, 3)``."""
    p = _powers(xyz)
    out = np.empty((len(xyz), len(TERMS), 3))
    for a in range(3):
        factors = [p[_E[:, b], :, b].T for b in range(3)]
        lower = np.maximum(_E[:, a] - 1, 0)
        factors[a] = _E[:, a] * p[lower, :, a].T
        out[:, :, a] = factors[0] * factors[1] * factors[2]
    return out


def substitute(coefficients, a, b) -> np.ndarray:
    """Coefficients of ``q(x') = p(a x' + b)`` (per axis ``a``, ``b``) from those of ``p``.

    Exact for the 19-term space, which is closed under this change of variables
    (each term expands into itself and lower terms, all of them terms).
    ``coefficients``: ``(..., 19)``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    T = np.zeros((len(TERMS), len(TERMS)))
    index = {e: k for k, e in enumerate(TERMS)}
    for k, e in enumerate(TERMS):  # x^e = prod (a x' + b)^e: sum over m <= e
        for m in np.ndindex(*(np.array(e) + 1)):
            weight = np.prod([comb(e[i], m[i]) * a[i] ** m[i] * b[i] ** (e[i] - m[i]) for i in range(3)])
            T[index[tuple(m)], k] += weight
    return np.asarray(coefficients, dtype=float) @ T.T


def determined_terms(design: np.ndarray, *, tol: float = RANK_TOL) -> np.ndarray:
    """Which terms the points determine: a boolean mask over :data:`TERMS`.

    Parameters
    ----------
    design : ndarray, shape (N, 19)
        :func:`soloff_design` in a centred, scaled frame.
    tol : float
        Relative tolerance of the rank test (singular values of the design with
        unit-norm columns).

    Notes
    -----
    Terms are dropped one at a time while the design is rank deficient: among
    the kept terms that no other kept term lies above (``X^2`` lies below
    ``X^3``, ``X^2Y``, ``X^2Z``), the first of the highest degree (last in
    proPTV's order) whose column the other kept columns span. The kept set
    stays closed under taking lower terms, so it spans the same functions in
    every translated and scaled frame.
    """
    norms = np.linalg.norm(design, axis=0)
    if not (norms > 0).all():
        raise DegenerateConfigurationError("world: a Soloff term is zero at every point")
    R = np.linalg.qr(design / norms, mode="r")
    floor = tol * np.linalg.svd(R, compute_uv=False)[0]

    def rank(mask):
        return int((np.linalg.svd(R[:, mask], compute_uv=False) > floor).sum())

    kept = np.ones(len(TERMS), dtype=bool)
    target = rank(kept)
    order = sorted(range(len(TERMS)), key=lambda k: (-sum(TERMS[k]), -k))
    while kept.sum() > target:
        for k in order:
            above = [j for j in np.flatnonzero(kept) if j != k and all(np.greater_equal(_E[j], _E[k]))]
            if kept[k] and not above and rank(kept & (np.arange(len(TERMS)) != k)) == target:
                kept[k] = False
                break
        else:  # no maximal term is dependent: cannot happen for a space closed under lower terms
            raise DegenerateConfigurationError("world: the points' Soloff design has a rank deficiency "
                                               "that no highest term explains")
    return kept


@dataclass(frozen=True, eq=False)
class SoloffCamera:
    """One camera of the Soloff model.

    Attributes
    ----------
    centre, scale : ndarray, shape (3,)
        The fitting frame: ``x' = (x - centre) / scale`` per axis.
    coefficients : ndarray, shape (2, 19)
        The polynomials of ``u`` and ``v`` in that frame, in :data:`TERMS` order;
        zero where a term was not determined.
    kept : ndarray of bool, shape (19,)
        The terms the calibration points determined (:func:`determined_terms`).
    M : ndarray, shape (3, 4)
        The normalised DLT of the same points: the start of the triangulation
        (the interface's ``M``; it is not the model's projection).
    rms : float
        In-sample reprojection RMS (px).
    image_size : (int, int)
    """

    centre: np.ndarray
    scale: np.ndarray
    coefficients: np.ndarray
    kept: np.ndarray
    M: np.ndarray
    rms: float = float("nan")
    image_size: tuple = (0, 0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", as_matrix(np.ravel(self.centre), "centre", (3,)))
        object.__setattr__(self, "scale", as_matrix(np.ravel(self.scale), "scale", (3,)))
        object.__setattr__(self, "coefficients", as_matrix(self.coefficients, "coefficients", (2, len(TERMS))))
        object.__setattr__(self, "M", as_matrix(self.M, "M", (3, 4)))
        kept = np.asarray(self.kept)
        if kept.shape != (len(TERMS),) or kept.dtype != bool:
            raise InputError(f"kept: expected {len(TERMS)} booleans")
        object.__setattr__(self, "kept", kept)
        if not (self.scale > 0).all():
            raise InputError(f"scale: must be positive, got {self.scale.tolist()}")
        if np.any(self.coefficients[:, ~kept] != 0):
            raise InputError("coefficients: a term that is not kept has a non-zero coefficient")

    @property
    def dropped(self) -> tuple[str, ...]:
        """Names of the terms the calibration points did not determine."""
        return tuple(n for n, k in zip(TERM_NAMES, self.kept) if not k)

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the calibration report must say beside this camera's numbers."""
        if not self.dropped:
            return ()
        return (f"the target determines {int(self.kept.sum())} of the {len(TERMS)} Soloff terms (rank test, "
                f"tolerance {RANK_TOL:g}): {', '.join(self.dropped)} dropped (set to 0); the fit is proPTV's "
                "polynomial only on the target's surfaces, and off them the dropped terms are unknown",)

    def describe(self) -> str:
        """The report's short description: the number of terms fitted."""
        return f"{int(self.kept.sum())}/{len(TERMS)} terms" + ("*" if self.dropped else "")

    def _local(self, world) -> np.ndarray:
        return (as_points(world, "world", 3) - self.centre) / self.scale

    def project(self, world) -> np.ndarray:
        """Observed pixels ``(u, v)`` of world points: the two polynomials."""
        return soloff_design(self._local(world)) @ self.coefficients.T

    def jacobian(self, world) -> np.ndarray:
        """``d (u, v) / d (X, Y, Z)`` at world points: shape ``(N, 2, 3)``."""
        grad = _design_gradient(self._local(world))
        return np.einsum("ck,nka->nca", self.coefficients, grad) / self.scale

    def raw_coefficients(self) -> np.ndarray:
        """The coefficients ``(2, 19)`` in the caller's world frame (proPTV's layout)."""
        return substitute(self.coefficients, 1.0 / self.scale, -self.centre / self.scale)

    def correct(self, pixels) -> np.ndarray:
        """Not defined: the volume polynomial has no ideal image; its rig reconstructs itself."""
        raise InputError("soloff: the volume polynomial has no image correction; reconstruct with "
                         "SoloffCamera.reconstruct_rig (RigModel.reconstruct does)")

    @classmethod
    def reconstruct_rig(cls, cameras, pixels, *, degenerate: str = "raise") -> np.ndarray:
        """3-D points of a rig of Soloff cameras (:func:`reconstruct_soloff`)."""
        return reconstruct_soloff(cameras, pixels, degenerate=degenerate)

    @classmethod
    def from_raw(cls, coefficients, M, *, image_size=(0, 0), centre=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)):
        """A camera from coefficients in the caller's frame (a proPTV file), evaluated in the frame
        ``centre``, ``scale`` (the calibrated volume's, for conditioning)."""
        coefficients = as_matrix(coefficients, "coefficients", (2, len(TERMS)))
        centre, scale = np.asarray(centre, dtype=float), np.asarray(scale, dtype=float)
        local = substitute(coefficients, scale, centre)
        # a term is kept if it or a term above it has a coefficient (the kept set is closed under lower terms)
        nonzero = coefficients.any(axis=0)
        kept = np.array([any(nonzero[j] for j in range(len(TERMS)) if all(_E[j] >= _E[k])) for k in range(len(TERMS))])
        local[:, ~kept] = 0.0  # already exactly zero: only zero terms contribute to them
        return cls(centre, scale, local, kept, M, image_size=tuple(image_size))

    def to_dict(self) -> dict:
        return {"model": "soloff", "terms": list(TERM_NAMES), "centre": self.centre.tolist(),
                "scale": self.scale.tolist(), "u": self.coefficients[0].tolist(), "v": self.coefficients[1].tolist(),
                "dropped": list(self.dropped), "M": self.M.tolist(), "rms": float(self.rms),
                "image_size": [int(x) for x in self.image_size]}

    @classmethod
    def from_dict(cls, d: dict) -> "SoloffCamera":
        """The camera :meth:`to_dict` described, every field checked.

        ``terms`` must list :data:`TERM_NAMES` in order; ``u`` and ``v`` are 19
        finite numbers each; ``dropped`` names the terms whose coefficients are
        zero (and only those may be); ``centre``, ``scale`` (positive) and ``M``
        (the DLT start) are required; ``rms`` and ``image_size`` are optional.
        """
        require_fields(d, ("model", "terms", "centre", "scale", "u", "v", "dropped", "M"), "d",
                       "the output of SoloffCamera.to_dict")
        if list(d["terms"]) != list(TERM_NAMES):
            raise InputError(f"terms: expected proPTV's 19 terms in order ({', '.join(TERM_NAMES)})")
        dropped = d["dropped"]
        if not isinstance(dropped, list) or not all(isinstance(t, str) and t in TERM_NAMES for t in dropped):
            raise InputError("dropped: expected a list of term names")
        kept = np.array([t not in dropped for t in TERM_NAMES])
        coefficients = np.array([as_matrix(d[a], a, (len(TERMS),)) for a in "uv"])
        if np.any(coefficients[:, ~kept] != 0):
            raise InputError("u/v: a dropped term has a non-zero coefficient")
        M = as_matrix(d["M"], "M", (3, 4))
        if np.linalg.matrix_rank(M) < 3:
            raise InputError("M: the triangulation start is not a projection matrix (rank < 3)")
        return cls(d["centre"], d["scale"], coefficients, kept, M, rms=number_field(d, "rms", required=False),
                   image_size=image_size_field(d))


def fit_soloff_camera(world, image, *, image_size=(0, 0)) -> SoloffCamera:
    """Fit the Soloff polynomials of one camera by linear least squares.

    Parameters
    ----------
    world : array_like, shape (N, 3)
        Calibration points, not coplanar, at least :data:`MIN_SOLOFF_POINTS`.
    image : array_like, shape (N, 2)
        Their observed pixels (origin top-left, centre of the top-left pixel at (0, 0), as proPTV).
    image_size : (int, int), optional

    Returns
    -------
    SoloffCamera
        The terms the points determine fitted, the others dropped (:func:`determined_terms`).

    Raises
    ------
    DegenerateConfigurationError
        Too few points, coplanar or duplicated points.
    """
    world, image = calibration_points(world, image, min_count=MIN_SOLOFF_POINTS, who="the Soloff fit")
    centre = world.mean(axis=0)
    scale = np.sqrt(((world - centre) ** 2).mean(axis=0))
    A = soloff_design((world - centre) / scale)
    kept = determined_terms(A)
    coefficients = np.zeros((2, len(TERMS)))
    coefficients[:, kept] = np.linalg.lstsq(A[:, kept], image, rcond=None)[0].T
    M = fit_dlt(world, image)
    camera = SoloffCamera(centre, scale, coefficients, kept, M, image_size=tuple(image_size))
    return SoloffCamera(centre, scale, coefficients, kept, M, rms=reprojection_rms(camera.project(world), image),
                        image_size=tuple(image_size))


def reconstruct_soloff(cameras, pixels, *, degenerate: str = "raise") -> np.ndarray:
    """3-D points whose Soloff projections match their pixels in every camera that sees them.

    Gauss-Newton on the stacked residuals ``F_c(X) - (u_c, v_c)`` of the cameras that see a point,
    started from the linear triangulation of the cameras' DLTs (:func:`~stereocal.triangulation.triangulate`
    on the observed pixels); a step that raises the cost is halved (up to 20 times). It stops when a
    step is below ``1e-12`` of the world frame's scale.

    Parameters
    ----------
    cameras : sequence of SoloffCamera
    pixels : sequence of ndarray, shape (N, 2)
        NaN where a camera does not see a point.
    degenerate : {"raise", "nan"}
        A point whose rays do not meet or whose iteration does not converge: refuse the batch, or leave it NaN.

    Returns
    -------
    ndarray, shape (N, 3)
        NaN for points fewer than two cameras see.
    """
    X = triangulate([c.M for c in cameras], pixels, degenerate=degenerate)
    seen = np.array([np.isfinite(np.asarray(p, dtype=float)).all(axis=1) for p in pixels])  # (C, N)
    scale = max(float(np.linalg.norm(c.scale)) for c in cameras)
    active = np.flatnonzero(np.isfinite(X).all(axis=1))
    for _ in range(_MAX_ITERATIONS):
        if not len(active):
            break
        r, J = _stacked(cameras, pixels, seen, X[active], active)
        with np.errstate(all="ignore"):
            step = _normal_step(J, r)
            step, X[active] = _halved(cameras, pixels, seen, X[active], active, step, (r * r).sum(axis=1))
        size = np.linalg.norm(step, axis=1)
        bad = ~np.isfinite(size)
        X[active[bad]] = np.nan
        # converged: a step below 1e-12 of the frame, or below the coordinates' own resolution
        floor = np.maximum(_STEP_TOL * scale, 8 * np.finfo(float).eps * np.abs(X[active]).max(axis=1))
        active = active[~bad & (size > floor)]
    if len(active):
        if degenerate == "raise":
            raise ConvergenceError(f"pixels: the Soloff triangulation did not converge for {len(active)} point(s) "
                                   f"(first: row {int(active[0])})")
        X[active] = np.nan
    if degenerate == "raise" and np.isnan(X[seen.sum(axis=0) >= 2]).any():
        raise ConvergenceError("pixels: the Soloff triangulation failed (a singular Jacobian) for some point(s)")
    return X


def _stacked(cameras, pixels, seen, X, rows, *, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Residuals ``(n, 2C)`` and Jacobians ``(n, 2C, 3)``, zero for the cameras that do not see a point."""
    r = np.zeros((len(X), 2 * len(cameras)))
    J = np.zeros((len(X), 2 * len(cameras), 3)) if jacobian else None
    for c, (cam, uv) in enumerate(zip(cameras, pixels)):
        s = seen[c, rows]
        if s.any():
            r[s, 2 * c:2 * c + 2] = cam.project(X[s]) - np.asarray(uv, dtype=float)[rows[s]]
            if jacobian:
                J[s, 2 * c:2 * c + 2] = cam.jacobian(X[s])
    return r, J


def _normal_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Gauss-Newton step of each point: ``-(J^T J)^-1 J^T r``, NaN where ``J^T J`` is singular."""
    JTJ = np.einsum("nka,nkb->nab", J, J)
    JTr = np.einsum("nka,nk->na", J, r)
    step = np.full(JTr.shape, np.nan)
    ok = np.abs(np.linalg.det(JTJ)) > 0
    if ok.any():
        step[ok] = -np.linalg.solve(JTJ[ok], JTr[ok][..., None])[..., 0]
    return step


def _halved(cameras, pixels, seen, X, rows, step, cost) -> tuple[np.ndarray, np.ndarray]:
    """Take each point's step, halving it (up to 20 times) where it would raise the cost."""
    step = step.copy()
    todo = np.flatnonzero(np.isfinite(step).all(axis=1))
    new = X.copy()
    for _ in range(20):
        if not len(todo):
            break
        trial = X[todo] + step[todo]
        r, _ = _stacked(cameras, pixels, seen, trial, rows[todo], jacobian=False)
        worse = (r * r).sum(axis=1) > cost[todo] * (1 + 1e-12) + 1e-300
        new[todo[~worse]] = trial[~worse]
        todo = todo[worse]
        step[todo] *= 0.5
    step[todo] = 0.0  # no step lowers the cost: the point is where it can be
    return step, new

