"""Rows of a boolean matrix as Python integers (bitsets), for fast station sweeps."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def rows_to_ints(mask: NDArray[np.bool_]) -> list[int]:
    """Encode each row of ``mask`` (shape ``(n, m)``) as an int with bit ``j`` = ``mask[:, j]``."""
    n, m = mask.shape
    nwords = max(1, -(-m // 64))
    packed = np.packbits(mask, axis=1, bitorder="little")
    padded = np.zeros((n, nwords * 8), dtype=np.uint8)
    padded[:, : packed.shape[1]] = packed
    words = padded.view("<u8")
    result: list[int] = words[:, 0].tolist()
    for w in range(1, nwords):
        column: list[int] = words[:, w].tolist()
        shift = 64 * w
        result = [r | (c << shift) for r, c in zip(result, column, strict=True)]
    return result


def ints_to_rows(values: list[int], m: int) -> NDArray[np.bool_]:
    """Inverse of :func:`rows_to_ints`: ``(len(values), m)`` boolean matrix."""
    nwords = max(1, -(-m // 64))
    full = (1 << 64) - 1
    words = np.empty((len(values), nwords), dtype="<u8")
    for w in range(nwords):
        shift = 64 * w
        words[:, w] = [(v >> shift) & full for v in values]
    bits = np.unpackbits(words.view(np.uint8), axis=1, bitorder="little")
    result: NDArray[np.bool_] = bits[:, :m].astype(bool)
    return result
