"""Small numerical helpers shared by the modules of the package."""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack

__all__ = ["median_last_axis", "singular_values", "eigh_stack", "solve_stack", "at_most", "mahalanobis_squared", "CHI2_95"]

#: The 95 % quantile of the chi-square distribution with 3 (and 2) degrees of freedom.
CHI2_95 = {3: 7.814727903251178, 2: 5.991464547107979}


def median_last_axis(a) -> np.ndarray:
    """``np.median(a, axis=-1)``, the same values, by a sort of each row.

    For the short rows of this package (a few to a few thousand values, many
    rows at once) the sort is several times cheaper than the selection
    ``np.median`` runs for an even count (two partitions). NaN sorts last, so a
    row with NaN does not give NaN as ``np.median`` would: callers pass finite values.
    """
    s = np.sort(a, axis=-1)
    n = s.shape[-1]
    if n == 0:
        return np.full(s.shape[:-1], np.nan)
    k = n // 2
    return s[..., k] if n % 2 else (s[..., k - 1] + s[..., k]) / 2.0


# numpy.linalg wraps every call in checks and conversions that cost as much as the
# work on the package's small matrices; these call the same LAPACK routines directly.


def singular_values(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.svd(A, compute_uv=False)`` by LAPACK's ``dgesdd``."""
    _, s, _, info = scipy.linalg.lapack.dgesdd(A, compute_uv=0)
    return s if info == 0 else np.linalg.svd(A, compute_uv=False)


def eigh_stack(N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.eigh`` of a short stack of symmetric matrices ``(S, n, n)``, by ``dsyevd``."""
    lam, vec = np.empty(N.shape[:2]), np.empty(N.shape)
    for k, matrix in enumerate(N):
        lam[k], vec[k], info = scipy.linalg.lapack.dsyevd(matrix, lower=1)
        if info:
            raise np.linalg.LinAlgError("Eigenvalues did not converge")
    return lam, vec


def solve_stack(N: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.solve`` of a short stack of matrices ``(S, n, n)`` for one right-hand side
    ``(n,)``, by ``dgesv``.

    Returns the solutions ``(S, n)`` and which matrices were exactly singular
    (LU met a zero pivot; their rows of the solution are NaN): the caller
    decides what a singular matrix means.
    """
    out = np.empty(N.shape[:2])
    singular = np.zeros(len(N), dtype=bool)
    for k, matrix in enumerate(N):
        _, _, out[k], info = scipy.linalg.lapack.dgesv(matrix, b)
        if info:
            singular[k] = True
            out[k] = np.nan
    return out, singular


def at_most(value: float, bound: float) -> str:
    """``"< 1e-10"`` when ``|value|`` is below ``bound``, else the value (``.1e``).

    For round-off differences that a notebook prints: their last digits
    depend on the processor's instructions, the bound does not.
    """
    return f"< {bound:.0e}" if abs(value) < bound else f"{value:.1e}"


def mahalanobis_squared(errors, cov) -> np.ndarray:
    """``e^T C^-1 e`` of each error ``(N, d)`` against its covariance ``(N, d, d)``; NaN where either
    is not finite or the covariance is singular."""
    errors, cov = np.asarray(errors, dtype=float), np.asarray(cov, dtype=float)
    out = np.full(len(errors), np.nan)
    ok = np.flatnonzero(np.isfinite(errors).all(axis=1) & np.isfinite(cov).all(axis=(1, 2)))
    if not len(ok):
        return out
    try:
        sol = np.linalg.solve(cov[ok], errors[ok][:, :, None])[:, :, 0]
        out[ok] = np.einsum("ni,ni->n", errors[ok], sol)
    except np.linalg.LinAlgError:  # one singular covariance: the others one by one
        for i in ok:
            try:
                out[i] = errors[i] @ np.linalg.solve(cov[i], errors[i])
            except np.linalg.LinAlgError:
                pass
    return out
