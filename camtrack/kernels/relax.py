"""The relaxation's minimisation, compiled (:func:`camtrack.tracking.relax.smoothest_within`)."""

from __future__ import annotations

import math

import numpy as np

from camtrack.kernels.backend import kernel

__all__ = ["hinge_descent"]


@kernel(cache=True, nogil=True)
def hinge_descent(q, r, limit, iterations):
    """Projected gradient descent with Nesterov's momentum on
    ``sum_k max(0, |p_(k-1) - 2 p_k + p_(k+1)| - limit)^2 / 2`` over ``|p_k - q_k| <= r_k``,
    from ``q``, in steps of ``1 / 16``.

    Parameters
    ----------
    q : ndarray, shape (N, 2)
    r : ndarray, shape (N,)
    limit : float
    iterations : int

    Returns
    -------
    ndarray, shape (N, 2)
    """
    n = q.shape[0]
    x = q.copy()
    y = q.copy()
    x_new = np.empty_like(q)
    g = np.zeros_like(q)
    t = 1.0
    for _ in range(iterations):
        for k in range(n):
            g[k, 0] = 0.0
            g[k, 1] = 0.0
        for k in range(1, n - 1):
            dx = y[k - 1, 0] - 2 * y[k, 0] + y[k + 1, 0]
            dy = y[k - 1, 1] - 2 * y[k, 1] + y[k + 1, 1]
            if limit > 0:
                norm = math.sqrt(dx * dx + dy * dy)
                f = (norm - limit) / norm if norm > limit else 0.0
                dx *= f
                dy *= f
            g[k - 1, 0] += dx
            g[k - 1, 1] += dy
            g[k, 0] -= 2 * dx
            g[k, 1] -= 2 * dy
            g[k + 1, 0] += dx
            g[k + 1, 1] += dy
        for k in range(n):
            ex = y[k, 0] - g[k, 0] / 16.0 - q[k, 0]
            ey = y[k, 1] - g[k, 1] / 16.0 - q[k, 1]
            norm = math.sqrt(ex * ex + ey * ey)
            if norm > r[k]:
                s = r[k] / norm
                ex *= s
                ey *= s
            x_new[k, 0] = q[k, 0] + ex
            x_new[k, 1] = q[k, 1] + ey
        t_new = 0.5 * (1 + math.sqrt(1 + 4 * t * t))
        beta = (t - 1) / t_new
        for k in range(n):
            y[k, 0] = x_new[k, 0] + beta * (x_new[k, 0] - x[k, 0])
            y[k, 1] = x_new[k, 1] + beta * (x_new[k, 1] - x[k, 1])
            x[k, 0] = x_new[k, 0]
            x[k, 1] = x_new[k, 1]
        t = t_new
    return x
