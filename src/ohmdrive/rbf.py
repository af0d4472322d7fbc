"""Radial basis function network, eqs. (8)-(9)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.errors import ScenarioError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RBFNetwork:
    """Gaussian RBF layer ``h_j(x) = exp(-||x - c_j||^2 / (2 b_j^2))`` (eq. 8).

    Attributes
    ----------
    centers : ndarray, shape (n, m)
        Centre ``c_j`` of each of the ``n`` neurons in the ``m``-dimensional input space.
    widths : ndarray, shape (n,)
        Width ``b_j`` of each neuron, > 0.
    """

    centers: FloatArray
    widths: FloatArray

    def __post_init__(self) -> None:
        c = np.asarray(self.centers, dtype=float)
        b = np.asarray(self.widths, dtype=float)
        if c.ndim != 2 or b.shape != (c.shape[0],):
            raise ScenarioError("centers must be (n, m) and widths (n,)", key="rbf")
        if not np.all(np.isfinite(b)) or np.any(b <= 0):
            raise ScenarioError("every width must be finite and > 0", key="rbf_width")
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "widths", b)
        inv = 1.0 / (2.0 * b**2)
        inv.flags.writeable = False
        object.__setattr__(self, "_inv_two_b2", inv)

    @property
    def size(self) -> int:
        """Number of neurons ``n``."""
        return int(self.centers.shape[0])

    @property
    def input_dim(self) -> int:
        """Input dimension ``m``."""
        return int(self.centers.shape[1])

    def activations(self, x: ArrayLike) -> FloatArray:
        """Hidden-layer outputs ``h(x)`` (eq. 8); ``x`` of shape (..., m) gives (..., n)."""
        xa = np.asarray(x, dtype=float)
        d2 = np.sum((xa[..., None, :] - self.centers) ** 2, axis=-1)
        inv: FloatArray = self._inv_two_b2  # type: ignore[attr-defined]
        out: FloatArray = np.exp(-d2 * inv)
        return out

    def output(self, weights: ArrayLike, x: ArrayLike) -> FloatArray:
        """Network output ``w^T h(x)`` (eq. 9)."""
        out: FloatArray = self.activations(x) @ np.asarray(weights, dtype=float)
        return out

    @classmethod
    def grid(cls, lower: float, upper: float, points: int, width: float, dim: int = 2
             ) -> RBFNetwork:
        """Centres on a regular ``points^dim`` grid over ``[lower, upper]^dim``, equal widths.

        Examples
        --------
        >>> RBFNetwork.grid(-6.0, 6.0, 7, 2.0).size
        49
        """
        centers, widths = _grid(lower, upper, points, width, dim)
        return cls(centers, widths)


@functools.lru_cache(maxsize=64)
def _grid(lower: float, upper: float, points: int, width: float, dim: int
          ) -> tuple[FloatArray, FloatArray]:
    """Centres and widths of :meth:`RBFNetwork.grid`, built once per argument set (the arrays
    are read-only, since every network of that grid shares them)."""
    if not (math.isfinite(lower) and math.isfinite(upper)) or upper <= lower:
        raise ScenarioError(f"need lower < upper, got [{lower}, {upper}]", key="rbf_range")
    if points < 1:
        raise ScenarioError(f"must be >= 1, got {points}", key="rbf_points")
    mid = np.array([0.5 * (lower + upper)])
    axis = np.linspace(lower, upper, points) if points > 1 else mid
    mesh = np.meshgrid(*([axis] * dim), indexing="ij")
    centers = np.stack([m.ravel() for m in mesh], axis=1)
    widths = np.full(centers.shape[0], float(width))
    centers.flags.writeable = False
    widths.flags.writeable = False
    return centers, widths


#: Below this, the anchor activation of the recurrence would lose digits: evaluate directly.
_RBF_TINY = 1e-100


def rbf_axis(x: float, lower: float, upper: float, step: float, n: int, inv_two_b2: float,
             ratio: float, out: Any) -> None:
    """``out[i] = exp(-(x - c_i)^2 / (2 b^2))``, centres ``c = linspace(lower, upper, n)``
    (scalar kernel).

    The 2-D RBF layer on a grid of centres (eq. 8) is separable: ``h_{ik} = g_i(x2) g_k(r)``,
    so a 7 x 7 layer needs 2 x 7 one-dimensional factors instead of 49 exponentials. The
    factors follow a recurrence from the middle centre ``m``: ``g_{i+1} = g_i q_i`` with
    ``q_{i+1} = q_i K``, ``K = exp(-2 s^2 / (2 b^2))`` (and the mirror image downwards, whose
    first ratio is K over the upward one), so one axis costs 2 exponentials whatever ``n``
    (``s`` and ``K`` are constants of the grid: :func:`rbf_grid_constants`).
    Far from the grid (anchor below 1e-100) it falls back to direct evaluation. Checked
    against :meth:`RBFNetwork.activations` by the tests.

    Parameters
    ----------
    x
        The input.
    lower
        First centre.
    upper
        Last centre.
    step
        Spacing of the centres ``s = (upper - lower) / (n - 1)`` (any value when ``n = 1``).
    n
        Number of centres.
    inv_two_b2
        ``1 / (2 b^2)``.
    ratio
        ``K = exp(-2 s^2 / (2 b^2))``.
    out
        The ``n`` factors.
    """
    if n == 1:
        d = x - 0.5 * (lower + upper)
        out[0] = math.exp(-(d * d) * inv_two_b2)
        return
    mid = n // 2
    dm = x - (lower + mid * step)
    g_mid = math.exp(-(dm * dm) * inv_two_b2)
    if g_mid > _RBF_TINY:
        k = ratio
        out[mid] = g_mid
        q0 = math.exp(step * (2.0 * dm - step) * inv_two_b2)
        q = q0
        g = g_mid
        for i in range(mid + 1, n):
            g *= q
            q *= k
            out[i] = g
        q = k / q0  # exp(-s (2 dm + s) / (2 b^2)): the downward ratio
        g = g_mid
        for i in range(mid - 1, -1, -1):
            g *= q
            q *= k
            out[i] = g
    else:
        for i in range(n):
            c = upper if i == n - 1 else lower + i * step
            d = x - c
            out[i] = math.exp(-(d * d) * inv_two_b2)


def rbf_grid_constants(lower: float, upper: float, n: int, width: float
                       ) -> tuple[float, float, float]:
    """``(s, 1 / (2 b^2), K)`` of :func:`rbf_axis` for ``n`` centres from ``lower`` to
    ``upper`` of width ``b``: constants of a grid, computed once (the same operations as
    per call, so the same numbers).

    Parameters
    ----------
    lower
        First centre.
    upper
        Last centre.
    n
        Number of centres.
    width
        Width ``b`` of every centre.
    """
    step = (upper - lower) / (n - 1) if n > 1 else 0.0
    inv_two_b2 = 1.0 / (2.0 * width * width)
    return step, inv_two_b2, math.exp(-2.0 * step * step * inv_two_b2)
