"""Local linear regression: CHIME's forward and inverse models are built from it (docs/algorithms.md §5).

A local linear map fitted on the k nearest data points of a query: y ≈ b + A·(z − q). Everything
here is batched over many queries at once (numpy ``(m, k, d)`` arrays), so that a model answers
a whole RRT step, or a whole competence test, with one call (about 20-30 µs of every numpy
call is Python overhead on our machines).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LocalFit", "fit_local", "predict_local"]


@dataclass(frozen=True)
class LocalFit:
    """Local linear maps y ≈ intercept + slope·(z − centre), one per query.

    Attributes:
        centre: ``(m, dz)`` the point each map is expanded around.
        intercept: ``(m, dy)`` the map's value at its centre.
        slope: ``(m, dy, dz)`` the Jacobian ∂y/∂z.
        residual: ``(m,)`` RMS residual of each fit on its own neighbours (its stability).
    """

    centre: np.ndarray
    intercept: np.ndarray
    slope: np.ndarray
    residual: np.ndarray

    def __call__(self, z: np.ndarray) -> np.ndarray:
        """Value of each map at ``z`` (``(m, dz)`` → ``(m, dy)``)."""
        return self.intercept + np.einsum("mij,mj->mi", self.slope, z - self.centre)


def fit_local(
    z_nbrs: np.ndarray, y_nbrs: np.ndarray, centre: np.ndarray, ridge: float = 1e-3, residual: bool = True
) -> LocalFit:
    """Least-squares local linear maps, one per row of neighbours.

    Args:
        z_nbrs: ``(m, k, dz)`` inputs of each query's k neighbours.
        y_nbrs: ``(m, k, dy)`` their outputs.
        centre: ``(m, dz)`` where each map is expanded (usually the query point).
        ridge: Tikhonov damping of the slope (in normalised units), so that degenerate
            neighbourhoods (k ≤ dz, collinear points) still give a bounded map.
        residual: whether to compute the fits' residuals (NaN otherwise).
    """
    m, k, dz = z_nbrs.shape
    x = np.empty((m, k, dz + 1))
    x[:, :, 0] = 1.0
    np.subtract(z_nbrs, centre[:, None, :], out=x[:, :, 1:])
    xt = x.transpose(0, 2, 1)
    gram = xt @ x
    diagonal = gram.reshape(m, -1)[:, :: dz + 2]
    diagonal[:, 1:] += ridge * k
    diagonal[:, 0] += 1e-12
    beta = np.linalg.solve(gram, xt @ y_nbrs)  # (m, dz + 1, dy)
    if residual:
        misfit = x @ beta - y_nbrs
        # .sum(axis=2).mean(axis=1) with the same arithmetic (mean = sum / count), less overhead
        res = np.sqrt(np.add.reduce(np.add.reduce(misfit * misfit, axis=2), axis=1) / k)
    else:
        res = np.full(m, np.nan)
    return LocalFit(centre, beta[:, 0, :], beta[:, 1:, :].transpose(0, 2, 1), res)


def predict_local(
    z_nbrs: np.ndarray, y_nbrs: np.ndarray, queries: np.ndarray, ridge: float = 1e-3
) -> np.ndarray:
    """Local linear prediction at each query from its neighbours: ``(m, dy)``."""
    return fit_local(z_nbrs, y_nbrs, queries, ridge, residual=False).intercept
