"""Compiled (numba) planner pipeline for narrow lattices (few lateral offsets).

One call does what :mod:`ohmdrive.planning.network` does with ~150 NumPy calls: obstacle
cuts, pruning sweeps, potential, conductances, the odd-station Schur complement, a banded
Cholesky solve, branch currents, the path extraction and the ``Plan`` edge arrays. The
arithmetic is the same (same formulas, same elimination), so results agree with the NumPy
path to rounding (tests compare both, and both against an independent sparse solve).
Compiled with ``cache=True``: the first process compiles (seconds), later ones load the
cached machine code. See ``docs/planner.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numba import njit

from ohmdrive.planning._prefetch import prefetch_read, prefetch_write

_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(fn: _F) -> _F:
    """``numba.njit`` with an on-disk cache (a later process loads the machine code)."""
    return cast(_F, njit(cache=True, nogil=True, error_model="numpy")(fn))


def _jit_inline(fn: _F) -> _F:
    """:func:`_jit`, inlined into its callers (hot inner steps shared by two kernels)."""
    return cast(_F, njit(cache=True, nogil=True, error_model="numpy", inline="always")(fn))


@_jit
def _slab(p: float, dp: float, half: float) -> tuple[float, float]:
    """Parameter interval in [0, 1] where ``|p + t dp| <= half`` (empty: lo > hi)."""
    if dp != 0.0:
        t1 = (-half - p) / dp
        t2 = (half - p) / dp
        return max(min(t1, t2), 0.0), min(max(t1, t2), 1.0)
    if abs(p) <= half:
        return 0.0, 1.0
    return 2.0, -1.0


@_jit
def segment_hits(
    xa: float,
    ya: float,
    xb: float,
    yb: float,
    rate: float,
    x0: float,
    y0: float,
    hl: float,
    hw: float,
) -> bool:
    """Slab test of one segment against one inflated box (as ``segments_hit_box``)."""
    ua = xa * rate - x0
    va = ya - y0
    lo, hi = _slab(ua, xb * rate - x0 - ua, hl)
    lo2, hi2 = _slab(va, yb - ya, hw)
    return max(lo, lo2) <= min(hi, hi2)


@_jit
def _window(
    stations: Any, rate: float, x0: float, half: float
) -> tuple[int, int]:
    """Superset of the stations within ``half`` of the box (as ``_station_window``)."""
    n = stations.size
    if abs(rate) < 1e-12:
        return 0, n
    a = (x0 - half) / rate
    b = (x0 + half) / rate
    lo, hi = min(a, b), max(a, b)
    k_lo = max(int(np.searchsorted(stations, lo)) - 2, 0)
    k_hi = min(int(np.searchsorted(stations, hi)) + 2, n)
    return k_lo, k_hi


@_jit_inline
def _pivot(lb: Any, p: int) -> float:
    """Replace column ``p``'s diagonal by its square root; returns its inverse, or 0.0 (and
    leaves the entry) if the pivot is not positive."""
    d = lb[p, 0]
    if not d > 0.0:
        return 0.0
    d = math.sqrt(d)
    lb[p, 0] = d
    return 1.0 / d


@_jit_inline
def _factor_column(lb: Any, p: int, kd: int, n: int, col: Any) -> bool:
    """Cholesky step of column ``p`` of the lower band ``lb`` (scale, then the rank-1 update
    of the trailing triangle); ``col`` is scratch. False if the pivot is not positive."""
    inv = _pivot(lb, p)
    if inv == 0.0:
        return False
    m = min(kd, n - 1 - p)
    last = 0
    for t in range(1, m + 1):
        v = lb[p, t]
        if v != 0.0:
            v *= inv
            lb[p, t] = v
            last = t
        col[t] = v
    for t in range(1, last + 1):  # rank-1 update of the trailing triangle
        v = col[t]
        if v != 0.0:
            q = p + t
            for s in range(t, last + 1):
                lb[q, s - t] -= v * col[s]
    return True


@_jit_inline
def _update_from(lb: Any, p: int, q_hi: int, kd: int, n: int) -> None:
    """Subtract factor column ``p``'s products from band columns ``p + 1 .. q_hi`` (all
    their rows): the first ``q_hi - p`` steps of column ``p``'s rank-1 update."""
    m = min(kd, n - 1 - p)
    for q in range(p + 1, min(q_hi, p + m) + 1):
        t = q - p
        v = lb[p, t]
        if v != 0.0:
            for s in range(t, m + 1):
                lb[q, s - t] -= v * lb[p, s]


@_jit_inline
def _scale_column(lb: Any, p: int, kd: int, n: int) -> bool:
    """Column ``p``'s pivot and scaling (as :func:`_factor_column`, without the update)."""
    inv = _pivot(lb, p)
    if inv == 0.0:
        return False
    for t in range(1, min(kd, n - 1 - p) + 1):
        v = lb[p, t]
        if v != 0.0:
            lb[p, t] = v * inv
    return True


@_jit_inline
def _factor_block4(lb: Any, p: int, kd: int, n: int) -> bool:
    """Cholesky steps of columns ``p .. p + 3`` (``p + 3 < n``): the four columns among
    themselves, then their four rank-1 updates of the trailing band applied together
    (each entry loaded and stored once for four products instead of four times).

    Every entry receives the same non-zero subtractions in the same order as four calls of
    :func:`_factor_column` (columns ``p``, ``p + 1``, ... in turn), plus subtractions of
    exact zeros where :func:`_factor_column` skips a zero factor (``x - 0 * y == x`` for
    finite ``y``), so for a finite band the factor is bitwise the same; ~20 % faster at
    the planner's bandwidth (kd = 23).
    """
    for i in range(4):
        if not _scale_column(lb, p + i, kd, n):
            return False
        _update_from(lb, p + i, p + 3, kd, n)
    m0 = min(kd, n - 1 - p)
    m1 = min(kd, n - 2 - p)
    m2 = min(kd, n - 3 - p)
    m3 = min(kd, n - 4 - p)
    for q in range(p + 4, min(p + 3 + kd, n - 1) + 1):
        # source column p + i holds row q at t_i = q - p - i and reaches rows q + s for
        # s <= e_i = m_i - t_i (a source that no longer reaches row q contributes 0)
        t0 = q - p
        t1 = t0 - 1
        t2 = t0 - 2
        t3 = t0 - 3
        a0 = lb[p, t0] if t0 <= m0 else 0.0
        a1 = lb[p + 1, t1] if t1 <= m1 else 0.0
        a2 = lb[p + 2, t2] if t2 <= m2 else 0.0
        a3 = lb[p + 3, t3] if t3 <= m3 else 0.0
        e0 = m0 - t0
        e1 = m1 - t1
        e2 = m2 - t2
        e3 = m3 - t3
        e_lo = min(min(e0, e1), min(e2, e3))
        e_hi = max(max(e0, e1), max(e2, e3))
        for s in range(0, e_lo + 1):
            x = lb[q, s] - a0 * lb[p, t0 + s]
            x -= a1 * lb[p + 1, t1 + s]
            x -= a2 * lb[p + 2, t2 + s]
            lb[q, s] = x - a3 * lb[p + 3, t3 + s]
        for s in range(max(e_lo + 1, 0), e_hi + 1):
            x = lb[q, s]
            if s <= e0:
                x -= a0 * lb[p, t0 + s]
            if s <= e1:
                x -= a1 * lb[p + 1, t1 + s]
            if s <= e2:
                x -= a2 * lb[p + 2, t2 + s]
            if s <= e3:
                x -= a3 * lb[p + 3, t3 + s]
            lb[q, s] = x
    return True


#: Rows the back substitution prefetches ahead of the row it works on (see ``_prefetch``).
_AHEAD = 16
#: Rows past the factorisation window (``kd``) prefetched for writing: the assembly zeroes
#: a whole even station's rows (one band row per unknown) about one station ahead; 96 rows
#: are ~4.5 stations of the paper's 21 offsets, ~2.4 of the compiled path's widest (40).
_AHEAD_WRITE = 96


@_jit_inline
def _prefetch_span(a: Any, start: int, count: int, write: bool) -> None:
    """Prefetch the cache lines of ``a.flat[start : start + count]`` (64-byte lines)."""
    if count <= 0:
        return
    step = max(64 // a.itemsize, 1)
    for t in range(start, start + count, step):
        if write:
            prefetch_write(a, t)
        else:
            prefetch_read(a, t)
    if write:
        prefetch_write(a, start + count - 1)
    else:
        prefetch_read(a, start + count - 1)


@_jit_inline
def _prefetch_row(lb: Any, q: int, write: bool) -> None:
    """Prefetch every cache line of row ``q`` of the 2-D array ``lb``."""
    _prefetch_span(lb, q * lb.shape[1], lb.shape[1], write)


@_jit_inline
def _back_substitute(lb: Any, rhs: Any, kd: int, n: int) -> None:
    """``L^T x = y`` in place on ``rhs`` for the factor in ``lb``."""
    for p in range(n - 1, -1, -1):  # L^T x = y
        if p >= _AHEAD:
            _prefetch_row(lb, p - _AHEAD, False)
        acc = rhs[p]
        m = min(kd, n - 1 - p)
        for t in range(1, m + 1):
            acc -= lb[p, t] * rhs[p + t]
        rhs[p] = acc / lb[p, 0]


@_jit
def _band_cholesky_solve(lb: Any, rhs: Any) -> bool:
    """Solve ``S x = rhs`` in place; ``lb[p, t] = S[p + t, p]`` (lower band, row per column).

    Right-looking banded Cholesky (LAPACK ``pbtf2``'s order), one column at a time, then
    the two triangular solves. The reference the tests hold the streamed, blocked solve
    (:func:`_schur_cholesky_solve`) to, bitwise; the planner does not call it.
    """
    n, w = lb.shape
    kd = w - 1
    col = np.empty(w)
    for p in range(n):
        if not _factor_column(lb, p, kd, n, col):
            return False
    for p in range(n):  # L y = rhs
        y = rhs[p] / lb[p, 0]
        rhs[p] = y
        if y != 0.0:
            m = min(kd, n - 1 - p)
            for t in range(1, m + 1):
                rhs[p + t] -= lb[p, t] * y
    _back_substitute(lb, rhs, kd, n)
    return True


@_jit
def _schur_cholesky_solve(
    lb: Any, rhs: Any, diag: Any, cidx: Any, nb_idx: Any, odd_c: Any, unknown: Any
) -> bool:
    """Assemble the odd-station Schur complement into ``lb`` and solve ``S x = rhs`` in
    place: :func:`_band_cholesky_solve` on the assembled band, streamed.

    ``lb`` (uninitialised) gets, per even station, its diagonal and then the products of
    odd station ``i`` (rows of even stations ``i`` and ``i + 1``), odd stations in order,
    only just before the factorisation reaches a column whose updates touch those rows;
    the forward substitution step of each column follows its factorisation. Every entry
    receives the same operations in the same order as assembling everything, factoring,
    then solving (bitwise equal results), but each band row is touched while it is in
    cache instead of in three passes over the whole band (10 km road: 20 MB of band).
    """
    n, w = lb.shape
    kd = w - 1
    n_even, n_off = cidx.shape
    n_odd = nb_idx.shape[0]
    n_st = unknown.shape[0]
    # stop[e]: first compressed index after even station e (unknowns are numbered in order)
    stop = np.zeros(n_even, dtype=np.int64)
    count = 0
    for e in range(n_even):
        if 2 * e < n_st:
            for j in range(n_off):
                if cidx[e, j] >= 0:
                    count += 1
        stop[e] = count
    col = np.empty(w)
    inited = 0  # even stations whose rows hold their diagonal and zeros
    done = 0  # odd stations assembled
    complete = 0  # rows that have received all their Schur products
    p = 0
    while p < n:
        block = 4 if p + 4 <= n else 1  # columns factored in this step
        need = min(p + block - 1 + kd, n - 1)
        while complete <= need:
            # odd station `done` adds to even stations done and done + 1: initialise them
            top = min(done + 1, n_even - 1)
            while inited <= top:
                e = inited
                lo = stop[e - 1] if e > 0 else 0
                for q in range(lo, stop[e]):
                    for t in range(w):
                        lb[q, t] = 0.0
                if 2 * e < n_st:
                    for j in range(n_off):
                        if cidx[e, j] >= 0:
                            lb[cidx[e, j], 0] = diag[2 * e, j]
                inited += 1
            if done < n_odd:
                i = done
                ko = 2 * i + 1
                if i + 2 < n_odd:  # the next odd stations' couplings
                    span = n_off * 6
                    _prefetch_span(odd_c, (i + 2) * span, span, False)
                    _prefetch_span(nb_idx, (i + 2) * span, span, False)
                    _prefetch_span(diag, (ko + 4) * n_off, n_off, False)
                for j in range(n_off):
                    if not unknown[ko, j]:
                        continue
                    wo = 1.0 / diag[ko, j]
                    for a in range(6):
                        pa = nb_idx[i, j, a]
                        if pa < 0:
                            continue
                        ca = odd_c[i, j, a] * wo
                        for b in range(6):
                            pb = nb_idx[i, j, b]
                            if pb >= pa:
                                lb[pa, pb - pa] -= ca * odd_c[i, j, b]
                done += 1
            complete = n if done >= n_odd else stop[done - 1]
        for r in range(p + kd + _AHEAD_WRITE, min(p + kd + _AHEAD_WRITE + block, n)):
            _prefetch_row(lb, r, True)  # rows about to be zeroed and assembled
        # columns p .. p + block - 1: _band_cholesky_solve's factorisation steps (four at
        # a time, bitwise the same), then their L y = rhs steps in order
        if block == 4:
            if not _factor_block4(lb, p, kd, n):
                return False
        elif not _factor_column(lb, p, kd, n, col):
            return False
        for c in range(p, p + block):
            m = min(kd, n - 1 - c)
            y = rhs[c] / lb[c, 0]
            rhs[c] = y
            if y != 0.0:
                for t in range(1, m + 1):
                    rhs[c + t] -= lb[c, t] * y
        p += block
    _back_substitute(lb, rhs, kd, n)
    return True


@_jit_inline
def _station_voltages(
    row: Any, k: int, x: Any, cidx: Any, unknown: Any, nb_idx: Any, odd_c: Any, diag: Any
) -> None:
    """Node voltages of station ``k`` into ``row``: even stations from the solution ``x``,
    odd ones from their (diagonal) rows of the nodal equations; 0 where not unknown."""
    n_off = row.size
    i = k // 2
    for j in range(n_off):
        row[j] = 0.0
        if k % 2 == 0:
            if cidx[i, j] >= 0:
                row[j] = x[cidx[i, j]]
        elif unknown[k, j]:
            s = 0.0
            for d in range(3):
                if nb_idx[i, j, d] >= 0:
                    s += odd_c[i, j, d] * x[nb_idx[i, j, d]]
                if nb_idx[i, j, 3 + d] >= 0:
                    s += odd_c[i, j, 3 + d] * x[nb_idx[i, j, 3 + d]]
            row[j] = s / diag[k, j]


@_jit_inline
def _edge_arrays(n_edges: int, with_current: bool) -> tuple[Any, Any, Any, Any]:
    """Edge arrays of the pruned network, in (node, direction) order: rear node, lateral
    step, resistance, current (empty without ``with_current``)."""
    return (
        np.empty(n_edges, dtype=np.int32),
        np.empty(n_edges, dtype=np.int8),
        np.empty(n_edges),
        np.empty(n_edges if with_current else 0),
    )


@_jit_inline
def _station_edges(
    k: int, e: int, g: Any, pruned: Any, v_k: Any, v_next: Any, with_current: bool, edges: Any
) -> int:
    """Write the pruned branches of station ``k`` to ``edges`` from index ``e`` (rear node,
    lateral step, resistance and, ``with_current``, the current from the voltages of
    stations ``k`` and ``k + 1``); returns the next free index."""
    edge_from, edge_dir, edge_res, edge_cur = edges
    n_off = g.shape[1]
    for j in range(n_off):
        for d in range(3):
            if pruned[k, j, d]:
                edge_from[e] = k * n_off + j
                edge_dir[e] = d - 1
                edge_res[e] = 1.0 / g[k, j, d]
                if with_current:
                    edge_cur[e] = (v_k[j] - v_next[j + d - 1]) * g[k, j, d]
                e += 1
    return e


@_jit
def plan_kernel(
    stations: Any,
    length: Any,
    offsets: Any,
    start: int,
    goal_mask: Any,
    bx0: Any,
    by0: Any,
    bhl: Any,
    bhw: Any,
    brate: Any,
    u_lat: Any,
    u_row: Any,
    obstacle_weight: float,
    obstacle_scale: float,
    reach: float,
    beta: float,
    by_current: bool,
) -> tuple[bool, Any, float, Any, Any, Any, Any]:
    """The planner for one problem; see :func:`ohmdrive.planning.network.plan`.

    Returns ``(ok, path_j, resistance, edge_from, edge_dir, edge_resistance, edge_current)``;
    ``ok`` is False when the start cannot reach the goal (the caller raises).
    """
    n_st = stations.size
    n_br = n_st - 1
    n_off = offsets.size
    n_box = bx0.size
    # --- branches inside the lattice, minus those that touch an obstacle
    alive = np.ones((n_br, n_off, 3), dtype=np.bool_)
    for k in range(n_br):
        alive[k, 0, 0] = False
        alive[k, n_off - 1, 2] = False
    for i in range(n_box):
        rate, x0, hl = brate[i], bx0[i], bhl[i]
        k_lo, k_hi = _window(stations, rate, x0, hl)
        k0 = max(k_lo - 1, 0)
        k1 = min(k_hi, n_br)
        for k in range(k0, k1):
            ua = stations[k] * rate - x0
            ub = stations[k + 1] * rate - x0
            if not (min(ua, ub) <= hl and max(ua, ub) >= -hl):
                continue
            xa, xb = stations[k], stations[k + 1]
            for j in range(n_off):
                for d in range(3):
                    if alive[k, j, d] and segment_hits(
                        xa, offsets[j], xb, offsets[j + d - 1], rate, x0, by0[i], hl, bhw[i]
                    ):
                        alive[k, j, d] = False
    # --- pruning: reachable from the start and able to reach a goal node
    fwd = np.zeros((n_st, n_off), dtype=np.bool_)
    fwd[0, start] = True
    for k in range(n_br):
        for j in range(n_off):
            if fwd[k, j]:
                for d in range(3):
                    if alive[k, j, d]:
                        fwd[k + 1, j + d - 1] = True
    active = np.zeros((n_st, n_off), dtype=np.bool_)
    for j in range(n_off):
        active[n_br, j] = fwd[n_br, j] and goal_mask[j]
    for k in range(n_br - 1, -1, -1):
        for j in range(n_off):
            if fwd[k, j]:
                for d in range(3):
                    if alive[k, j, d] and active[k + 1, j + d - 1]:
                        active[k, j] = True
                        break
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0)
    if not active[0, start]:
        return (
            False, empty_i, 0.0, np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int8),
            empty_f, empty_f,
        )
    # --- potential, h = exp(-beta U / 2), conductances of the pruned branches
    # stations no obstacle reaches share one row, exp(-beta U_lat / 2), computed once
    # (the same numbers: exp of the same argument); a station an obstacle reaches restarts
    # from U_lat at its first obstacle, gets all their terms, then its own exponentials
    # (u_lat holds one lateral row per target-pull choice, u_row[k] is station k's row)
    scale = -0.5 * beta
    h_lat = np.empty(u_lat.shape)
    for r in range(u_lat.shape[0]):
        for j in range(n_off):
            h_lat[r, j] = math.exp(u_lat[r, j] * scale)
    h = np.empty((n_st, n_off))
    for k in range(n_st):
        r = u_row[k]
        for j in range(n_off):
            h[k, j] = h_lat[r, j]
    near = np.zeros(n_st, dtype=np.bool_)
    for i in range(n_box):
        rate, x0, hl, hw, y0 = brate[i], bx0[i], bhl[i], bhw[i], by0[i]
        k_lo, k_hi = _window(stations, rate, x0, hl + reach)
        for k in range(k_lo, k_hi):
            u = stations[k] * rate - x0
            if abs(u) <= hl + reach:
                if not near[k]:
                    near[k] = True
                    for j in range(n_off):
                        h[k, j] = u_lat[u_row[k], j]
                du = max(abs(u) - hl, 0.0)
                for j in range(n_off):
                    dv = max(abs(offsets[j] - y0) - hw, 0.0)
                    dist = math.hypot(du, dv)
                    h[k, j] += obstacle_weight * math.exp(-dist / obstacle_scale)
    for k in range(n_st):
        if near[k]:
            for j in range(n_off):
                h[k, j] = math.exp(h[k, j] * scale)
    # (arrays below are written in full by their loops: no zero-fill pass, which on a long
    # road is one more trip through memory)
    g = np.empty((n_br, n_off, 3))
    pruned = np.empty((n_br, n_off, 3), dtype=np.bool_)
    n_edges = 0
    for k in range(n_br):
        for j in range(n_off):
            for d in range(3):
                if active[k, j] and alive[k, j, d] and active[k + 1, j + d - 1]:
                    g[k, j, d] = (h[k, j] * h[k + 1, j + d - 1]) * (1.0 / length[k, d])
                    pruned[k, j, d] = True
                    n_edges += 1
                else:
                    g[k, j, d] = 0.0
                    pruned[k, j, d] = False
    last_row = n_br
    path = np.empty(n_st, dtype=np.int64)
    if by_current:
        # --- nodal analysis: odd stations eliminated exactly, banded Cholesky on the even
        unknown = active.copy()
        for j in range(n_off):
            if goal_mask[j]:
                unknown[last_row, j] = False
        n_pad = n_st | 1
        n_odd = (n_pad - 1) // 2
        n_even = n_odd + 1
        diag = np.empty((n_pad, n_off))
        for k in range(n_pad):
            for j in range(n_off):
                diag[k, j] = 1.0
                if k < n_st and unknown[k, j]:
                    s = 0.0
                    if k < n_br:
                        s = (g[k, j, 0] + g[k, j, 1]) + g[k, j, 2]
                    if k > 0:
                        if j + 1 < n_off:
                            s += g[k - 1, j + 1, 0]
                        s += g[k - 1, j, 1]
                        if j > 0:
                            s += g[k - 1, j - 1, 2]
                    diag[k, j] = s
        # even unknowns only, station-major (inactive and grounded nodes drop out: a
        # shorter system and, where few nodes are active, a narrower band)
        cidx = np.empty((n_even, n_off), dtype=np.int64)
        size = 0
        for i in range(n_even):
            for j in range(n_off):
                cidx[i, j] = -1
                if 2 * i < n_st and unknown[2 * i, j]:
                    cidx[i, j] = size
                    size += 1
        nb_idx = np.empty((n_odd, n_off, 6), dtype=np.int32)
        odd_c = np.empty((n_odd, n_off, 6))  # couplings to the even neighbours
        kd = 0
        for i in range(n_odd):
            ko = 2 * i + 1
            for j in range(n_off):
                for a in range(6):
                    nb_idx[i, j, a] = -1
                    odd_c[i, j, a] = 0.0
                if not unknown[ko, j]:
                    continue
                lo = size
                hi = -1
                for d in range(3):  # behind: (2i, j - d) via g[2i, j - d, d]
                    jp = j - (d - 1)
                    if 0 <= jp < n_off and cidx[i, jp] >= 0 and g[ko - 1, jp, d] != 0.0:
                        odd_c[i, j, d] = g[ko - 1, jp, d]
                        nb_idx[i, j, d] = cidx[i, jp]
                        lo = min(lo, cidx[i, jp])
                        hi = max(hi, cidx[i, jp])
                    jq = j + d - 1  # ahead: (2i + 2, j + d) via g[2i + 1, j, d]
                    if (
                        ko < n_br
                        and 0 <= jq < n_off
                        and cidx[i + 1, jq] >= 0
                        and g[ko, j, d] != 0.0
                    ):
                        odd_c[i, j, 3 + d] = g[ko, j, d]
                        nb_idx[i, j, 3 + d] = cidx[i + 1, jq]
                        lo = min(lo, cidx[i + 1, jq])
                        hi = max(hi, cidx[i + 1, jq])
                kd = max(kd, hi - lo)
        lb = np.empty((size, kd + 1))  # filled as the factorisation reaches it
        x = np.zeros(size)
        x[cidx[0, start]] = 1.0
        if not _schur_cholesky_solve(lb, x, diag, cidx, nb_idx, odd_c, unknown):
            raise np.linalg.LinAlgError("banded Cholesky failed")
        # --- one pass: the voltages of station k + 1, the walk's step from station k (the
        # largest outgoing current, first maximum wins) and station k's edge arrays
        # (allocated after the solve's scratch arrays: freed, those then leave a hole
        # under the outputs that the next call reuses, instead of a heap top that the
        # allocator returns to the system and the next call faults in again: +18 % at
        # 10 km when allocated first)
        edges = _edge_arrays(n_edges, True)
        v_k = np.empty(n_off)
        v_next = np.empty(n_off)
        _station_voltages(v_k, 0, x, cidx, unknown, nb_idx, odd_c, diag)
        j = start
        path[0] = j
        e = 0
        for k in range(n_br):
            _station_voltages(v_next, k + 1, x, cidx, unknown, nb_idx, odd_c, diag)
            c0 = (v_k[j] - v_next[j - 1]) * g[k, j, 0] if pruned[k, j, 0] else -np.inf
            c1 = (v_k[j] - v_next[j]) * g[k, j, 1] if pruned[k, j, 1] else -np.inf
            c2 = (v_k[j] - v_next[j + 1]) * g[k, j, 2] if pruned[k, j, 2] else -np.inf
            best = 1 if c1 > c0 else 0
            if c2 > max(c0, c1):
                best = 2
            j += best - 1
            path[k + 1] = j
            e = _station_edges(k, e, g, pruned, v_k, v_next, True, edges)
            v_k, v_next = v_next, v_k
    else:
        # --- minimum resistance: dynamic programme over the stations
        cost = np.full(n_off, np.inf)
        cost[start] = 0.0
        new = np.empty(n_off)
        choice = np.zeros((n_br, n_off), dtype=np.int64)
        for k in range(n_br):
            for jq in range(n_off):
                best_c = np.inf
                best_d = 0
                for d in range(3):
                    jp = jq - (d - 1)
                    if 0 <= jp < n_off:
                        gg = g[k, jp, d]
                        cand = cost[jp] + (1.0 / gg if gg != 0.0 else np.inf)
                        if cand < best_c:
                            best_c = cand
                            best_d = d
                choice[k, jq] = best_d
                new[jq] = best_c
            cost[:] = new
        best_c = np.inf
        j = 0
        for jq in range(n_off):
            if goal_mask[jq] and cost[jq] < best_c:
                best_c = cost[jq]
                j = jq
        path[n_br] = j
        for k in range(n_br - 1, -1, -1):
            j -= choice[k, j] - 1
            path[k] = j
        edges = _edge_arrays(n_edges, False)
        no_voltages = np.zeros(0)
        e = 0
        for k in range(n_br):
            e = _station_edges(k, e, g, pruned, no_voltages, no_voltages, False, edges)
    resistance = 0.0
    for k in range(n_br):
        resistance += 1.0 / g[k, path[k], path[k + 1] - path[k] + 1]
    edge_from, edge_dir, edge_res, edge_cur = edges
    return True, path, resistance, edge_from, edge_dir, edge_res, edge_cur


# --- smoothing: blends and polyline collision tests -------------------------------------


@_jit
def _blend3(s: float, g2: bool) -> tuple[float, float, float]:
    """Unit blend and its two derivatives (as :func:`ohmdrive.planning.path.blend`)."""
    if g2:
        s2 = s * s
        return (
            s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
            30.0 * s2 * (1.0 - 2.0 * s + s2),
            60.0 * s * (1.0 - 3.0 * s + 2.0 * s2),
        )
    phase = math.pi * (s - 0.5)
    sin = math.sin(phase)
    return 0.5 * (1.0 + sin), 0.5 * math.pi * math.cos(phase), -0.5 * math.pi**2 * sin


@_jit
def polyline_clear(
    x: Any, y: Any, bx0: Any, by0: Any, bhl: Any, bhw: Any, brate: Any
) -> bool:
    """True iff the polyline ``(x, y)`` touches no inflated box (as ``polyline_hits``).

    For increasing ``x`` only the segments whose ``x`` range may meet a box's are tested
    (``searchsorted``, generous by 1e-9 relative); the exact slab test decides.
    """
    n_seg = x.size - 1
    increasing = True
    for s in range(n_seg):
        if not x[s + 1] >= x[s]:
            increasing = False
            break
    for i in range(bx0.size):
        rate, x0, hl = brate[i], bx0[i], bhl[i]
        s0, s1 = 0, n_seg
        if increasing and abs(rate) >= 1e-12:
            a = (x0 - hl) / rate
            b = (x0 + hl) / rate
            a, b = min(a, b), max(a, b)
            a -= 1e-9 * (1.0 + abs(a))
            b += 1e-9 * (1.0 + abs(b))
            s0 = max(int(np.searchsorted(x, a)) - 1, 0)
            s1 = min(int(np.searchsorted(x, b, side="right")), n_seg)
        for s in range(s0, s1):
            if segment_hits(x[s], y[s], x[s + 1], y[s + 1], rate, x0, by0[i], hl, bhw[i]):
                return False
    return True


@_jit
def blend_clear(
    xa: float,
    xb: float,
    ya: float,
    yb: float,
    grid: Any,
    g2: bool,
    bx0: Any,
    by0: Any,
    bhl: Any,
    bhw: Any,
    brate: Any,
) -> bool:
    """True iff the blend ``(xa, ya) -> (xb, yb)``, sampled at ``xa``, the (increasing)
    ``grid`` points strictly inside and ``xb``, clears every box (as ``_clips``)."""
    i0 = int(np.searchsorted(grid, xa, side="right"))
    i1 = int(np.searchsorted(grid, xb))
    m = max(i1 - i0, 0)
    xs = np.empty(m + 2)
    ys = np.empty(m + 2)
    xs[0] = xa
    xs[m + 1] = xb
    for k in range(m):
        xs[k + 1] = grid[i0 + k]
    span = xb - xa
    rise = yb - ya
    for k in range(m + 1):
        b, _, _ = _blend3((xs[k] - xa) / span, g2)
        ys[k] = ya + rise * b
    ys[m + 1] = yb
    return polyline_clear(xs, ys, bx0, by0, bhl, bhw, brate)


@_jit
def path_samples(
    grid: Any,
    x_start: Any,
    x_end: Any,
    y_start: Any,
    y_end: Any,
    y0: float,
    g2: bool,
) -> tuple[Any, Any, Any, Any, Any]:
    """Samples ``x`` (grid and transition ends), ``y``, ``y'``, ``psi``, ``kappa`` of the
    piecewise flat/blended path (as ``evaluate_transitions``)."""
    n_tr = x_start.size
    ends = np.empty(2 * n_tr)  # sorted: transitions are sorted and do not overlap
    for i in range(n_tr):
        ends[2 * i] = x_start[i]
        ends[2 * i + 1] = x_end[i]
    xs = np.empty(grid.size + ends.size)  # sorted union of the grid and the ends
    n = 0
    a = 0
    b = 0
    while a < grid.size or b < ends.size:
        if b >= ends.size or (a < grid.size and grid[a] <= ends[b]):
            v = grid[a]
            a += 1
        else:
            v = ends[b]
            b += 1
        if n == 0 or v != xs[n - 1]:
            xs[n] = v
            n += 1
    xs = xs[:n]
    ys = np.empty(n)
    dy = np.zeros(n)
    psi = np.zeros(n)
    kappa = np.zeros(n)
    i = -1  # the last transition starting at or before x (xs increases)
    for k in range(n):
        x = xs[k]
        while i + 1 < n_tr and x_start[i + 1] <= x:
            i += 1
        ys[k] = y0 if i < 0 else y_end[i]
        if i >= 0 and x < x_end[i]:
            span = x_end[i] - x_start[i]
            rise = y_end[i] - y_start[i]
            b0, db, d2b = _blend3((x - x_start[i]) / span, g2)
            ys[k] = y_start[i] + rise * b0
            d1 = rise * db / span
            d2 = rise * d2b / (span * span)
            dy[k] = d1
            psi[k] = math.atan(d1)
            kappa[k] = d2 / (1.0 + d1 * d1) ** 1.5
    return xs, ys, dy, psi, kappa
