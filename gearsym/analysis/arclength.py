"""Pseudo-arclength pieces shared by every continuation: the tangent and the corrector.

A continuation problem supplies ``residual(X) -> (G, DG, M)``: the residual
``G`` (``k`` equations), its Jacobian ``DG`` (``k x (k + 1)``) and the
monodromy ``M`` at ``X``. The curve ``G = 0`` is followed along unit tangents;
each predicted point is corrected by Newton on ``G = 0`` plus the arclength
condition ``t . (X - X_pred) = 0``.
"""

from __future__ import annotations

import numpy as np


def tangent(DG: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The unit null vector of ``DG``, oriented like ``previous``."""
    A = np.vstack([DG, previous[None, :]])
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    t /= np.linalg.norm(t)
    return t if t @ previous >= 0 else -t


def correct(residual, X_pred: np.ndarray, t: np.ndarray, *, newton_tol: float, corrector_tol: float,
            max_newton: int):
    """Newton on ``G = 0`` and the arclength condition from ``X_pred``.

    Returns ``(X, DG, M, iterations)`` at the corrected point, or ``None``
    when Newton fails (a singular matrix, or no convergence within
    ``max_newton`` iterations). Converged means ``|G| < newton_tol (1 + |X|)``
    and a last step below ``corrector_tol (1 + |X|)``.
    """
    X = X_pred.copy()
    for it in range(1, max_newton + 1):
        G, DG, M = residual(X)
        F = np.append(G, t @ (X - X_pred))
        try:
            dX = np.linalg.solve(np.vstack([DG, t[None, :]]), -F)
        except np.linalg.LinAlgError:
            return None
        X = X + dX
        scale = 1.0 + np.linalg.norm(X)
        if np.linalg.norm(G) < newton_tol * scale and np.linalg.norm(dX) < corrector_tol * scale:
            G, DG, M = residual(X)
            return X, DG, M, it
    return None
