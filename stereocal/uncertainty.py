"""First-order uncertainty of a calibration and of every point it reconstructs.

Every step of the linear model and of the paper's method is a linear least-squares
fit, so the propagation of pixel noise through them is exact to first order and
cheap: each step's solution is differentiated with respect to the pixels it was
fitted to (the implicit function theorem on its normal equations), and the steps
are chained.

For one camera with calibration pixels ``z = (u_1..u_N, v_1..v_N)`` of independent
noise ``sigma`` (px, per coordinate), the parameters

``phi = (vec M, a, b)``
    ``M`` the projection matrix (12 entries, as the package scales it), and for
    the paper's method the coefficients ``a`` of ``delta_u`` and ``b`` of
    ``delta_v`` (eq. 7)

get the covariance ``sigma^2 J J^T`` with ``J = d phi / d z``:

* the linear model: ``M`` is the DLT (eq. 5) of all the points;
* the paper's method (Section 4): ``M_initial`` is the DLT of the central points
  (step 1); the targets ``delta = M_initial X - u`` (eq. 6) depend on the pixels
  directly and through ``M_initial``; the polynomials (eq. 7) are fitted to them at
  the noisy pixels (the design matrix moves with the pixels too); the corrected
  points move with the pixels and the coefficients; ``M`` is refitted to them
  (eq. 8). All the cross-covariances between ``M``, ``a`` and ``b`` follow from
  the one Jacobian.

A reconstructed point (eq. 9) then gets the covariance of its triangulation from
the parameters of every camera (cameras independent: each has its own pixels)
and from the noise of its own observed pixels.

What is not propagated: the *choices* a method makes from the data (the number
of central points step 1 grows to, the orders chosen by cross-validation, the
improved variant's central points), which are discrete and held fixed; and the
Hartley normalisation of the normalised DLT, held at its value (its effect on the
solution is of second order on exact data).

M and the polynomials share a gauge (notebook 06): the covariance of ``phi`` is
singular in that direction, and only what does not depend on the gauge, points
and projections, is validated (by Monte Carlo coverage, notebook 09).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .numeric import CHI2_95, mahalanobis_squared
from .polynomial import design_from_exponents, design_gradients
from .radial import fit_radial_alignment, radial_jacobian
from .triangulation import triangulate
from .validation import MAX_IMAGE_SIDE, as_points, check_numbers

#: Largest pixel noise (px) a calibration may assume: a noise beyond the largest image side means nothing,
#: and its square must not overflow.
MAX_PIXEL_SIGMA = float(MAX_IMAGE_SIDE)

__all__ = ["dlt_jacobian", "CameraUncertainty", "camera_uncertainty", "world_frame", "in_frame",
           "first_step_jacobian", "point_covariances", "mahalanobis_squared", "residual_sigma",
           "paper_residual_sigma", "n_parameters", "supports", "rig_uncertainties", "CHI2_95", "MAX_PIXEL_SIGMA"]



def _depths(M: np.ndarray, world: np.ndarray) -> np.ndarray:
    return world @ M[2, :3] + M[2, 3]


def _projection_gradients(M: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``d u / d vec(M)`` and ``d v / d vec(M)`` of ``project(M, X)`` for every point, each ``(N, 12)``."""
    Xh = np.column_stack([world, np.ones(len(world))])
    w = Xh @ M[2]
    u, v = (Xh @ M[0]) / w, (Xh @ M[1]) / w
    grad_u, grad_v = np.zeros((len(world), 12)), np.zeros((len(world), 12))
    grad_u[:, 0:4] = Xh / w[:, None]
    grad_u[:, 8:12] = -(u / w)[:, None] * Xh
    grad_v[:, 4:8] = Xh / w[:, None]
    grad_v[:, 8:12] = -(v / w)[:, None] * Xh
    return grad_u, grad_v


def _m34_jacobian(world: np.ndarray, pixels: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``d vec(M) / d z`` ``(12, 2N)`` of the paper's DLT (eq. 5, ``m34`` fixed), at its solution ``M``.

    The 11 unknowns ``t`` solve ``A t = b`` by least squares, with the rows
    ``[X 1 0 0 -u X]``, ``[0 0 X 1 -v X]`` and ``b = (u, v)``: the implicit
    derivative of the normal equations, ``dt = -(A^T A)^-1 (dA^T r + A^T (dA t - db))``,
    where a pixel moves one row: ``d row_u / d u = (0, ..., -X)`` and ``d b_u / d u = 1``.
    ``M`` may carry the package's sign (``m34 = -1``).
    """
    n = len(world)
    s = M[2, 3]
    t = (M / s).ravel()[:11]
    Xh = np.column_stack([world, np.ones(n)])
    u, v = pixels[:, 0], pixels[:, 1]
    A = np.zeros((2 * n, 11))
    A[:n, 0:4] = Xh
    A[n:, 4:8] = Xh
    A[:n, 8:11] = -u[:, None] * world
    A[n:, 8:11] = -v[:, None] * world
    r = A @ t - np.concatenate([u, v])
    scale = np.linalg.norm(A, axis=0)  # equilibrated: world in mm and pixels in the thousands
    scale[scale == 0] = 1.0
    As = A / scale
    G_inv = np.linalg.inv(As.T @ As)
    # d(A^T r) / d u_i = (d row_u/du)^T r_u + row_u^T (d row_u/du . t - 1) = -X_i r_u e_{8:11} - row_u w_i,
    # with w_i = m3 . Xh_i (m34 = 1): the depth of the point
    w = Xh @ np.append(t[8:11], 1.0)
    grad = np.zeros((11, 2 * n))
    grad[8:11, :n] = -(world * r[:n, None]).T
    grad[8:11, n:] = -(world * r[n:, None]).T
    grad[:, :n] -= (A[:n] * w[:, None]).T
    grad[:, n:] -= (A[n:] * w[:, None]).T
    dt = -(G_inv @ (grad / scale[:, None])) / scale[:, None]
    J = np.zeros((12, 2 * n))
    J[:11] = s * dt
    return J


def _normalized_jacobian(world: np.ndarray, pixels: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``d vec(M) / d z`` ``(12, 2N)`` of Hartley's normalised DLT, at its solution ``M`` (scaled to
    ``|m3| = 1``), with the normalising similarities held fixed: the perturbed smallest
    eigenvector of ``N = A^T A``, ``dm = -(N - lambda I)^+ dN m``."""
    from .linear import dlt_design_matrix, hartley_transforms

    n = len(world)
    Tw, Ti = hartley_transforms(world, pixels)
    wn = world @ Tw[:3, :3].T + Tw[:3, 3]
    pn = pixels @ Ti[:2, :2].T + Ti[:2, 2]
    A = dlt_design_matrix(wn, pn)  # rows 2i (u) and 2i + 1 (v)
    Ti_inv = np.linalg.inv(Ti)
    m = (Ti @ M @ np.linalg.inv(Tw)).ravel()
    m /= np.linalg.norm(m)
    lam, vec = np.linalg.eigh(A.T @ A)
    pinv = (vec[:, 1:] / (lam[1:] - lam[0])) @ vec[:, 1:].T  # (N - lambda I)^+ on the complement of m
    Xh = np.column_stack([wn, np.ones(n)])
    r = A @ m
    J = np.zeros((12, 2 * n))
    for axis, rows in ((0, slice(0, None, 2)), (1, slice(1, None, 2))):
        # a normalised pixel coordinate moves row 2i (+axis): d row / d p = (0, ..., -Xh) in the m3 block
        dA_m = -(Xh @ m[8:12])  # d(row . m) / dp
        dN_m = np.zeros((12, n))
        dN_m[8:12] = -(Xh * r[rows][:, None]).T  # dA^T (A m)
        dN_m += A[rows].T * dA_m  # A^T (dA m)
        dm = -pinv @ dN_m * Ti[axis, axis]  # per pixel of the caller (normalisation: a scale)
        dMn = dm.T.reshape(n, 3, 4)
        dM = Ti_inv @ dMn @ Tw  # back to the caller's coordinates
        J[:, axis * n:(axis + 1) * n] = dM.reshape(n, 12).T
    # the package scales M to |m3| = 1 (and a sign): the derivative of that scaling
    Mu = (Ti_inv @ m.reshape(3, 4) @ Tw)
    norm = np.linalg.norm(Mu[2, :3])
    sign = np.sign(np.vdot(Mu, M))
    m3 = Mu[2, :3]
    dnorm = (m3 @ J.reshape(3, 4, 2 * n)[2, :3]) / norm
    J = sign * (J / norm - np.outer(Mu.ravel(), dnorm) / norm**2)
    return J


def dlt_jacobian(world, pixels, M, formulation: str = "m34") -> np.ndarray:
    """``d vec(M) / d z`` ``(12, 2N)`` of the DLT (eq. 5) of ``pixels`` at its solution ``M``, with
    ``z = (u_1..u_N, v_1..v_N)``: how each entry of ``M`` moves with each pixel coordinate."""
    world = as_points(world, "world", 3)
    pixels = as_points(pixels, "pixels", 2)
    if formulation == "m34":
        return _m34_jacobian(world, pixels, np.asarray(M, dtype=float))
    if formulation == "normalized":
        return _normalized_jacobian(world, pixels, np.asarray(M, dtype=float))
    raise InputError(f"formulation: expected 'm34' or 'normalized', got {formulation!r}")


@dataclass(frozen=True, eq=False)
class CameraUncertainty:
    """The covariance of a camera's parameters ``phi = (vec M, a, b)`` (see the module docstring).

    Attributes
    ----------
    covariance : ndarray (p, p)
        ``sigma^2 J J^T`` with ``J = d phi / d z`` of the calibration pixels.
    sigma : float
        The pixel noise (px, per coordinate) it assumes, also the default noise of new observations.
    n_polynomial : (int, int)
        How many of ``phi`` are ``a`` and ``b`` (0, 0 for the linear model).
    frame : (ndarray (3,), float)
        ``(c, s)``: ``M`` of ``phi`` is the camera in the world frame ``X' = (X - c) / s``, scaled to
        ``|m3| = 1`` (:func:`in_frame`); ``(0, 1)``, the caller's frame, by default. A frame centred on
        the calibration points keeps the covariance exact wherever the world origin lies
        (:func:`rig_uncertainties`).
    """

    covariance: np.ndarray
    sigma: float
    n_polynomial: tuple = (0, 0)
    frame: tuple = (np.zeros(3), 1.0)

    def to_dict(self) -> dict:
        return {"sigma": self.sigma, "n_polynomial": list(self.n_polynomial), "covariance": self.covariance.tolist(),
                "frame": {"centre": [float(x) for x in self.frame[0]], "scale": float(self.frame[1])}}

    @classmethod
    def from_dict(cls, d: dict, n_parameters: int) -> "CameraUncertainty":
        """The uncertainty :meth:`to_dict` wrote, for a camera of ``n_parameters`` parameters."""
        if not isinstance(d, dict):
            raise InputError("uncertainty: expected an object")
        sigma = d.get("sigma")
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not 0 <= sigma <= MAX_PIXEL_SIGMA:
            raise InputError(f"uncertainty.sigma: expected a pixel noise from 0 to {MAX_PIXEL_SIGMA:g} px, "
                             f"got {sigma!r:.40}")
        sizes = d.get("n_polynomial", [0, 0])
        if not (isinstance(sizes, list) and len(sizes) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                                     and x >= 0 for x in sizes)
                and 12 + sum(sizes) == n_parameters):
            raise InputError(f"uncertainty.n_polynomial: expected two coefficient counts adding up to "
                             f"{n_parameters - 12}, got {sizes!r:.40}")
        cov = d.get("covariance")
        if not isinstance(cov, list) or len(cov) != n_parameters:
            raise InputError(f"uncertainty.covariance: expected a {n_parameters} x {n_parameters} matrix")
        check_numbers(cov, "uncertainty.covariance")
        cov = np.asarray(cov, dtype=float)
        if cov.shape != (n_parameters, n_parameters) or not np.isfinite(cov).all():
            raise InputError(f"uncertainty.covariance: expected a finite {n_parameters} x {n_parameters} matrix")
        sizes = d.get("n_polynomial", [0, 0])
        frame = d.get("frame", {"centre": [0.0, 0.0, 0.0], "scale": 1.0})
        try:
            check_numbers(frame["centre"], "uncertainty.frame.centre")
            centre = np.asarray(frame["centre"], dtype=float)
            scale = frame["scale"]
            ok = (centre.shape == (3,) and np.isfinite(centre).all() and not isinstance(scale, bool)
                  and isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0)
        except (TypeError, KeyError, ValueError):
            ok = False
        if not ok:
            raise InputError("uncertainty.frame: expected {\"centre\": [cx, cy, cz], \"scale\": s > 0}, finite")
        size = float(np.abs(cov).max())
        if np.abs(cov - cov.T).max() > 1e-9 * size:
            raise InputError("uncertainty.covariance: not symmetric, so not a covariance")
        with np.errstate(all="ignore"):
            eig = np.linalg.eigvalsh(cov) if size * n_parameters < 1e300 else np.array([-np.inf])
        if not eig[0] >= -1e-9 * max(eig[-1], 0.0):  # round-off: -6e-18 relative in the study's files
            raise InputError(f"uncertainty.covariance: not positive semi-definite (eigenvalue {eig[0]:.3g}), so "
                             "not a covariance")
        return cls(0.5 * (cov + cov.T), float(sigma), tuple(int(x) for x in sizes), (centre, float(scale)))


def _axis_terms(poly, uv):
    """Design matrix of one fitted polynomial and its derivatives with respect to the observed ``u, v``."""
    st = poly.scaling.apply(uv)
    D = design_from_exponents(st, poly.exponents)
    ds, dt = design_gradients(st, poly.exponents)
    return D, ds / poly.scaling.su, dt / poly.scaling.sv


def first_step_jacobian(camera, world, pixels, formulation: str | None = None) -> np.ndarray:
    """``d vec(M_initial) / d z`` of step 1: the DLT of the central points embedded in the columns of all the
    pixels, or the radial alignment of every point (:func:`~stereocal.radial.radial_jacobian`)."""
    world, pixels = as_points(world, "world", 3), as_points(pixels, "pixels", 2)
    formulation = formulation or camera.formulation
    n = len(world)
    if camera.first_step == "radial":
        fit = fit_radial_alignment(world, pixels, camera.distortion_centre)
        return radial_jacobian(world, pixels, fit)
    central = np.asarray(camera.central)
    J1c = dlt_jacobian(world[central], pixels[central], camera.M_initial, formulation)
    J1 = np.zeros((12, 2 * n))
    J1[:, central] = J1c[:, :len(central)]
    J1[:, n + central] = J1c[:, len(central):]
    return J1


def _paper_jacobian(camera, world: np.ndarray, pixels: np.ndarray, formulation: str) -> tuple[np.ndarray, tuple]:
    """``d phi / d z`` of the paper's method (Section 4, steps 1-3) for one camera; see the module docstring."""
    n = len(world)
    u, v = pixels[:, 0], pixels[:, 1]
    J1 = first_step_jacobian(camera, world, pixels, formulation)
    Pu, Pv = _projection_gradients(camera.M_initial, world)
    ideal = np.column_stack([(np.column_stack([world, np.ones(n)]) @ camera.M_initial[k]) for k in range(3)])
    targets = (ideal[:, 0] / ideal[:, 2] - u, ideal[:, 1] / ideal[:, 2] - v)
    blocks, corrected, dcorrected_local, designs = [], [], [], []
    for axis, (poly, target, P) in enumerate(((camera.error_model.du, targets[0], Pu),
                                              (camera.error_model.dv, targets[1], Pv))):
        D, Du, Dv = _axis_terms(poly, pixels)
        a = poly.coef
        resid = target - D @ a
        G_inv = np.linalg.inv(D.T @ D)
        # d(D^T (t - D a)) / dz = D^T dt - D^T dD a + dD^T r, with dt = P J1 - (the pixel's own coordinate)
        rhs = (D.T @ P) @ J1
        rhs[:, axis * n:(axis + 1) * n] -= D.T
        rhs[:, :n] -= (D * (Du @ a)[:, None]).T
        rhs[:, n:] -= (D * (Dv @ a)[:, None]).T
        rhs[:, :n] += (Du * resid[:, None]).T
        rhs[:, n:] += (Dv * resid[:, None]).T
        blocks.append(G_inv @ rhs)
        corrected.append(pixels[:, axis] + D @ a)
        dcorrected_local.append((Du @ a, Dv @ a))
        designs.append(D)
    c = np.column_stack(corrected)
    # step 3: M refitted to the corrected points (eq. 8); dc = local terms + D da
    JM_c = dlt_jacobian(world, c, camera.M, formulation)  # d vec M / d c
    JM = np.zeros((12, 2 * n))
    for axis in range(2):
        cols = JM_c[:, axis * n:(axis + 1) * n]
        du_local, dv_local = dcorrected_local[axis]
        JM[:, :n] += cols * (du_local + (axis == 0))
        JM[:, n:] += cols * (dv_local + (axis == 1))
        JM += (cols @ designs[axis]) @ blocks[axis]
    return np.vstack([JM, blocks[0], blocks[1]]), (blocks[0].shape[0], blocks[1].shape[0])


def world_frame(world) -> tuple[np.ndarray, float]:
    """``(c, s)`` of the frame ``X' = (X - c) / s`` centred on the points: their centroid and RMS distance."""
    world = as_points(world, "world", 3)
    c = world.mean(axis=0)
    s = float(np.sqrt(((world - c) ** 2).sum(axis=1).mean()))
    return c, (s if s > 0 else 1.0)


def in_frame(M, frame) -> np.ndarray:
    """``M`` in the frame ``(c, s)``: ``M [[s I, c], [0, 1]]``, scaled to ``|m3| = 1`` with its sign kept
    (the scaling of :func:`dlt_jacobian`'s normalised DLT). The caller's frame ``(0, 1)`` leaves M as it is."""
    M = np.asarray(M, dtype=float)
    c, s = frame
    if s == 1.0 and not np.any(c):
        return M
    Mf = M @ np.vstack([np.column_stack([s * np.eye(3), c]), [0.0, 0.0, 0.0, 1.0]])
    return Mf / np.linalg.norm(Mf[2, :3])


def _identity(frame) -> bool:
    return frame[1] == 1.0 and not np.any(frame[0])


def camera_uncertainty(camera, world, pixels, sigma: float, *, formulation: str | None = None,
                       frame=None) -> CameraUncertainty:
    """The covariance of one calibrated camera's parameters from the noise ``sigma`` (px) of the pixels it
    was fitted to (``world``, ``pixels``: the camera's calibration points, in the order of the fit).

    ``camera`` is a :class:`~stereocal.methods.LinearCamera` (its DLT, by default normalised) or a
    :class:`~stereocal.correction.PaperCamera` (its own formulation: by default the paper's m34 DLT in
    steps 1 and 3). ``frame`` ``(c, s)``: propagate in the world frame ``X' = (X - c) / s``
    (:class:`CameraUncertainty`), where the normalised DLT's derivatives are those of the same fit,
    whatever the caller's origin; the m34 DLT, which depends on the origin, only in the caller's frame.
    """
    from dataclasses import replace

    from .correction import PaperCamera
    from .methods import LinearCamera

    world = as_points(world, "world", 3, min_count=6)
    pixels = as_points(pixels, "pixels", 2, min_count=6)
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"sigma: expected a non-negative pixel noise, got {sigma!r}")
    frame = (np.zeros(3), 1.0) if frame is None else (np.asarray(frame[0], dtype=float), float(frame[1]))
    if isinstance(camera, PaperCamera):
        form = formulation or camera.formulation
        if not _identity(frame):
            if form != "normalized":
                raise InputError("frame: the paper's m34 DLT depends on the world origin; its uncertainty is "
                                 "propagated in the caller's frame only")
            world = (world - frame[0]) / frame[1]
            initial = (fit_radial_alignment(world, pixels, camera.distortion_centre).M
                       if camera.first_step == "radial" else in_frame(camera.M_initial, frame))
            camera = replace(camera, M=in_frame(camera.M, frame), M_initial=initial)
        J, sizes = _paper_jacobian(camera, world, pixels, form)
        return CameraUncertainty(sigma**2 * (J @ J.T), float(sigma), sizes, frame)
    if isinstance(camera, LinearCamera):
        form = formulation or "normalized"
        if not _identity(frame) and form != "normalized":
            raise InputError("frame: the m34 DLT depends on the world origin; its uncertainty is propagated in the "
                             "caller's frame only")
        J = dlt_jacobian((world - frame[0]) / frame[1], pixels, in_frame(camera.M, frame), form)
        return CameraUncertainty(sigma**2 * (J @ J.T), float(sigma), frame=frame)
    raise InputError(f"camera: no propagation for {type(camera).__name__} (the linear model and the paper's "
                     "method have one)")


def _corrected_and_local(camera, uv: np.ndarray):
    """Corrected pixels of observations (NaN where the camera does not see a point), ``d c / d u_obs``
    ``(N, 2, 2)`` and ``d c / d (a, b)`` blocks (zero where the camera does not see the point)."""
    from .correction import PaperCamera

    seen = np.isfinite(uv).all(axis=1)
    local = np.zeros((len(uv), 2, 2))
    local[seen] = np.eye(2)
    if not isinstance(camera, PaperCamera):
        return uv.copy(), local, []
    designs, c = [], uv.copy()
    for axis, poly in enumerate((camera.error_model.du, camera.error_model.dv)):
        D = np.zeros((len(uv), len(poly.coef)))
        D[seen], Du, Dv = _axis_terms(poly, uv[seen])
        c[seen, axis] += D[seen] @ poly.coef
        local[seen, axis, 0] += Du @ poly.coef
        local[seen, axis, 1] += Dv @ poly.coef
        designs.append(D)
    return c, local, designs


def _triangulation_gradients(Ms, corrected, X):
    """``d X / d vec(M_k)`` ``(N, 3, 12)`` and ``d X / d c_k`` ``(N, 3, 2)`` of eq. (9) per camera, by
    central differences (the solve is smooth; steps scaled to each entry)."""
    out_M, out_c = [], []
    for k, (M, c) in enumerate(zip(Ms, corrected)):
        gM = np.zeros((len(X), 3, 12))
        scale = np.abs(M).max()
        for j in range(12):
            h = 1e-6 * max(abs(M.flat[j]), 1e-3 * scale)
            plus, minus = M.copy(), M.copy()
            plus.flat[j] += h
            minus.flat[j] -= h
            Xp = triangulate([plus if i == k else Mi for i, Mi in enumerate(Ms)], corrected, degenerate="nan")
            Xm = triangulate([minus if i == k else Mi for i, Mi in enumerate(Ms)], corrected, degenerate="nan")
            gM[:, :, j] = (Xp - Xm) / (2 * h)
        gc = np.zeros((len(X), 3, 2))
        for axis in range(2):
            h = 1e-4  # px
            cp, cm = c.copy(), c.copy()
            cp[:, axis] += h
            cm[:, axis] -= h
            Xp = triangulate(Ms, [cp if i == k else ci for i, ci in enumerate(corrected)], degenerate="nan")
            Xm = triangulate(Ms, [cm if i == k else ci for i, ci in enumerate(corrected)], degenerate="nan")
            gc[:, :, axis] = (Xp - Xm) / (2 * h)
        out_M.append(gM)
        out_c.append(gc)
    return out_M, out_c


def point_covariances(model, uncertainties, pixels, sigma_obs=None) -> tuple[np.ndarray, np.ndarray]:
    """3-D points of observations and their ``(N, 3, 3)`` covariances (first order, eq. 9).

    ``model`` is the calibrated rig (:class:`~stereocal.methods.RigModel`),
    ``uncertainties`` one :class:`CameraUncertainty` per camera, ``pixels`` one
    ``(N, 2)`` array per camera (NaN where a camera does not see a point), and
    ``sigma_obs`` the noise of the observed pixels (px; per camera, default each
    calibration's ``sigma``). NaN covariances where a point cannot be triangulated.
    """
    cameras = model.cameras
    if len(uncertainties) != len(cameras) or len(pixels) != len(cameras):
        raise InputError("uncertainties/pixels: one per camera of the model")
    uvs = [np.asarray(p, dtype=float) for p in pixels]
    for k, uv in enumerate(uvs):
        if uv.ndim != 2 or uv.shape != (len(uvs[0]), 2) or np.isinf(uv).any():
            raise InputError(f"pixels[{k}]: expected a finite (N, 2) array (NaN where the camera does not see a point)")
    sigma_obs = [u.sigma for u in uncertainties] if sigma_obs is None else list(np.broadcast_to(sigma_obs, len(cameras)))
    frame = uncertainties[0].frame
    if any(not (np.array_equal(u.frame[0], frame[0]) and u.frame[1] == frame[1]) for u in uncertainties):
        raise InputError("uncertainties: every camera's covariance must be in the same world frame")
    Ms = [in_frame(cam.M, frame) for cam in cameras]
    n = len(uvs[0])
    X, cov = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
    for start in range(0, n, POINT_CHUNK):  # bounded memory: the gradients are (points, 3, parameters)
        part = slice(start, min(start + POINT_CHUNK, n))
        X[part], cov[part] = _point_covariances(cameras, Ms, uncertainties, [uv[part] for uv in uvs], sigma_obs)
    return X * frame[1] + frame[0], cov * frame[1] ** 2


#: Points whose covariances are computed together (the gradients of 20,000 points take about 100 MB).
POINT_CHUNK = 20_000


def _point_covariances(cameras, Ms, uncertainties, uvs, sigma_obs):
    parts = [_corrected_and_local(cam, uv) for cam, uv in zip(cameras, uvs)]
    corrected = [p[0] for p in parts]
    X = triangulate(Ms, corrected, degenerate="nan")
    if not np.isfinite(X).any():
        return X, np.full((len(X), 3, 3), np.nan)
    gM, gc = _triangulation_gradients(Ms, corrected, X)
    cov = np.zeros((len(X), 3, 3))
    for k, (unc, (c, local, designs)) in enumerate(zip(uncertainties, parts)):
        # d X / d phi_k = [dX/dM, dX/dc_u D_u, dX/dc_v D_v]
        blocks = [gM[k]] + [gc[k][:, :, axis, None] * D[:, None, :] for axis, D in enumerate(designs)]
        G = np.concatenate(blocks, axis=2)
        if G.shape[2] != len(unc.covariance):
            raise InputError(f"uncertainties[{k}]: {len(unc.covariance)} parameters for a camera with {G.shape[2]}")
        cov += np.einsum("nip,pq,njq->nij", G, unc.covariance, G, optimize=True)  # the calibration's share
        H = gc[k] @ local  # the point's own pixels, through its correction
        cov += sigma_obs[k] ** 2 * np.einsum("nik,njk->nij", H, H)
    cov[~np.isfinite(X).all(axis=1)] = np.nan
    return X, cov


def residual_sigma(camera, world, pixels, n_parameters: int) -> float:
    """The pixel noise a calibration's own residuals imply: ``sqrt(sum |r|^2 / (2N - p))`` with ``p`` the
    parameters fitted (degrees of freedom counted). It includes any misfit of the model, not only noise."""
    world = as_points(world, "world", 3)
    pixels = as_points(pixels, "pixels", 2)
    dof = 2 * len(world) - n_parameters
    if dof < 1:
        raise InputError(f"pixels: {len(world)} points leave no degree of freedom for {n_parameters} parameters: "
                         "too few points to estimate the noise")
    r = pixels - camera.project(world)
    r = r[np.isfinite(r).all(axis=1)]
    return float(np.sqrt((r**2).sum() / dof))


def paper_residual_sigma(camera, world, pixels, *, frame=None) -> float:
    """The pixel noise the paper's method's own residuals imply, free of its first step's error:
    ``sqrt(|Q r|^2 / (2N - rank K))``.

    ``r = c(z) - project(M, X)`` are the calibration points' residuals in the corrected image (eq. 8's
    fit, ``c`` the correction of eq. 7) and ``K = [D, -dP/dM]`` the directions in which the model's
    parameters ``(a, b, M)`` move them (the polynomials' design matrices and the projection's gradient);
    ``Q`` projects onto what no change of the parameters can produce. To first order every effect of
    the noise on the fitted parameters moves ``r`` inside the span of ``K`` (``dr = dz + K dphi``, the
    correction's own slope ``1 + d delta / d u`` taken as 1), so ``Q r`` is the noise alone, with
    ``2N - rank K`` degrees of freedom, as for one least-squares fit of all the parameters.

    :func:`residual_sigma` divides ``|r|^2`` by ``2N - p`` as if the method were such a fit; it is not:
    step 1 fits ``M_initial`` to the 21 central points only, and its error stays in every residual
    (a lens-free rig's 0.3 px of noise came out as 0.47 px on average, the propagated 95 % ellipsoids
    holding 99.6 % of the points). A misfit of the model outside the span of ``K`` (a lens the
    polynomial cannot follow) still counts. ``frame`` ``(c, s)``: ``K``'s projection part is taken in the
    world frame ``X' = (X - c) / s`` (the residuals are the same in any frame; their rank is not, where
    the origin lies far from the points).
    """
    world = as_points(world, "world", 3)
    pixels = as_points(pixels, "pixels", 2)
    predicted = camera.project(world)  # K at the model's pixels: at the observed ones, D would hold the noise
    keep = np.isfinite(predicted).all(axis=1)
    world, pixels, predicted = world[keep], pixels[keep], predicted[keep]
    n = len(world)
    c, scale = (np.zeros(3), 1.0) if frame is None else frame
    M, world = in_frame(camera.M, (np.asarray(c, dtype=float), float(scale))), (world - c) / scale
    Xh = np.column_stack([world, np.ones(n)])
    Pu, Pv = _projection_gradients(M, world)
    polys = (camera.error_model.du, camera.error_model.dv)
    Du, Dv = (_axis_terms(poly, predicted)[0] for poly in polys)
    K = np.zeros((2 * n, Du.shape[1] + Dv.shape[1] + 12))
    K[:n, :Du.shape[1]], K[n:, Du.shape[1]:-12] = Du, Dv
    K[:n, -12:], K[n:, -12:] = -Pu, -Pv
    w = Xh @ M[2]
    r = np.concatenate([pixels[:, axis] + D @ poly.coef - (Xh @ M[axis]) / w
                        for axis, (poly, D) in enumerate(zip(polys, (_axis_terms(p, pixels)[0] for p in polys)))])
    norms = np.linalg.norm(K, axis=0)
    U, s, _ = np.linalg.svd(K[:, norms > 0] / norms[norms > 0], full_matrices=False)
    rank = int((s > s[0] * 1e-10).sum()) if len(s) else 0
    dof = 2 * n - rank
    if dof < 1 or not np.isfinite(r).all():
        raise InputError(f"pixels: {n} points leave the paper's method no residual degree of freedom: too few "
                         "points to estimate the noise")
    Qr = r - U[:, :rank] @ (U[:, :rank].T @ r)
    return float(np.sqrt(Qr @ Qr / dof))


def n_parameters(camera) -> int:
    """Parameters a camera's fit estimated from its pixels (the degrees of freedom it used): 11 for a
    DLT, plus the polynomial coefficients of the paper's method."""
    from .correction import PaperCamera

    if isinstance(camera, PaperCamera):
        return 11 + len(camera.error_model.du.coef) + len(camera.error_model.dv.coef)
    return 11


def supports(model) -> bool:
    """Whether every camera of a rig has a propagation (the linear model, the paper's method, the improved
    variant)."""
    from .correction import PaperCamera
    from .methods import LinearCamera

    return all(isinstance(c, (PaperCamera, LinearCamera)) for c in model.cameras)


def rig_uncertainties(model, points, sigma=None) -> list[CameraUncertainty]:
    """One :class:`CameraUncertainty` per camera of a rig calibrated on ``points`` (each camera on the
    points it sees). ``sigma``: the pixel noise, one value or one per camera; by default estimated from
    each camera's residuals (which includes the model's misfit, not only noise): :func:`residual_sigma`
    for the linear model, :func:`paper_residual_sigma` for the paper's method (the improved variant and
    the radial first step too), whose degrees of freedom ``2N - p`` do not count (it overestimated a
    lens-free rig's 0.3 px as 0.47).

    Where every camera's DLT is normalised (the linear model, the radial first step) the covariances are
    propagated in the frame of the calibration points (:func:`world_frame`), so that the points' sigmas do
    not depend on where the world origin lies; the paper's m34 DLT depends on it by definition, and its
    rig is propagated in the caller's frame."""
    from .correction import PaperCamera

    sigmas = [None] * len(model.cameras) if sigma is None else list(np.broadcast_to(sigma, len(model.cameras)))
    frame = world_frame(points.world) if all(_formulation(c) == "normalized" for c in model.cameras) else None
    out = []
    for c, cam in enumerate(model.cameras):
        world, uv = points.view(c)
        if sigmas[c] is None and isinstance(cam, PaperCamera):
            residual_sigma(cam, world, uv, n_parameters(cam))  # refuses a set with no degree of freedom left
            s = paper_residual_sigma(cam, world, uv, frame=frame)
        else:
            s = residual_sigma(cam, world, uv, n_parameters(cam)) if sigmas[c] is None else float(sigmas[c])
        out.append(camera_uncertainty(cam, world, uv, s, frame=frame))
    return out


def _formulation(camera) -> str:
    return getattr(camera, "formulation", "normalized")
