"""Radial basis function network, eqs. (8)-(9)."""

from __future__ import annotations

import math
from dataclasses import dataclass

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
        object.__setattr__(self, "_inv_two_b2", 1.0 / (2.0 * b**2))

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
        if not (math.isfinite(lower) and math.isfinite(upper)) or upper <= lower:
            raise ScenarioError(f"need lower < upper, got [{lower}, {upper}]", key="rbf_range")
        if points < 1:
            raise ScenarioError(f"must be >= 1, got {points}", key="rbf_points")
        mid = np.array([0.5 * (lower + upper)])
        axis = np.linspace(lower, upper, points) if points > 1 else mid
        mesh = np.meshgrid(*([axis] * dim), indexing="ij")
        centers = np.stack([m.ravel() for m in mesh], axis=1)
        return cls(centers, np.full(centers.shape[0], float(width)))
