"""Compiled kernels for MIRA-PRM's mission-flow and inspection priors and its exact sampler.

The mission flow f_m (guide cells counted, then a separable Gaussian blur with scipy's reflect
boundary) and the inspection kernel windows are evaluated only at the cells a run needs, and
`draw` samples the mixture p exactly: it picks a component, then draws from that field's PMF
by proposal and rejection, so no dense field is ever built. The clearance and geometry kernels
it shares are in `fields.py`; `priors.py` keeps the dense reference implementation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mira.planners.geometry.collision import supercover_cells
from mira.planners.mira_prm.fields import _band, narrowness_at
from mira.planners.prepared import grid_pool

# ------------------------------------------------------------------------------ mission flow


@njit(cache=True, nogil=True)
def _reflect(i: int, n: int) -> int:
    """scipy.ndimage's 'reflect' boundary (d c b a | a b c d | d c b a) for any offset."""
    period = 2 * n
    i = i % period
    if i < 0:
        i += period
    return i if i < n else period - 1 - i


def leg_cells(polys: np.ndarray, starts: np.ndarray, h: int, w: int,
              count: np.ndarray) -> np.ndarray:
    """Unique supercover cells of each leg's guide polyline, with K(x) counted into `count`.

    polys holds every guide's vertices back to back, leg j in starts[j]:starts[j+1]. A cell
    meets a segment when its closed square does: 2 |dc (r - r0) - dr (c - c0)| <= |dr| + |dc|.
    Returns the (leg, cell) list as (n, 2) cells, one row per leg and distinct cell.
    """
    pool = grid_pool((h, w), "leg-stamp", np.int32, -1)
    stamp = pool.borrow()
    try:
        return _leg_cells(polys, starts, h, w, count, stamp)
    finally:
        pool.give_back(stamp)


@njit(cache=True, nogil=True)
def _leg_cells(polys: np.ndarray, starts: np.ndarray, h: int, w: int, count: np.ndarray,
               stamp: np.ndarray) -> np.ndarray:
    """`leg_cells` on a caller's stamp array (all -1 on entry, and again on exit)."""
    out = np.empty((64, 2), dtype=np.int64)
    n = 0
    for j in range(starts.shape[0] - 1):
        a, b = starts[j], starts[j + 1]
        if b <= a:
            continue
        last = b - 1 if b - a > 1 else b
        for s in range(a, last):
            r0, c0 = polys[s, 0], polys[s, 1]
            r1, c1 = (polys[s + 1, 0], polys[s + 1, 1]) if b - a > 1 else (r0, c0)
            # The segment's supercover walked, then visited in row-major order: the cells a
            # scan of its bounding box would meet, at the cost of the walk.
            seg = supercover_cells(r0, c0, r1, c1)
            c_lo = min(c0, c1)
            span = max(c0, c1) - c_lo + 1
            keys = (seg[:, 0] - min(r0, r1)) * span + (seg[:, 1] - c_lo)
            for i in np.argsort(keys, kind="mergesort"):
                r, c = seg[i, 0], seg[i, 1]
                if r < 0 or r >= h or c < 0 or c >= w or stamp[r, c] == j:
                    continue
                stamp[r, c] = j
                count[r, c] += 1
                if n == out.shape[0]:
                    bigger = np.empty((2 * n, 2), dtype=np.int64)
                    bigger[:n] = out
                    out = bigger
                out[n, 0] = r
                out[n, 1] = c
                n += 1
    for i in range(n):
        stamp[out[i, 0], out[i, 1]] = -1
    return out[:n]


def row_blur(count: np.ndarray, cells: np.ndarray, wts: np.ndarray) -> np.ndarray:
    """The count field blurred along rows only (reflect boundary), scattered from its cells.

    R(r, c) = sum_a w[a] K(r, reflect(c + a)): cell y adds w[z - c] K(r, y) to R(r, c) for
    every preimage z of y under the reflection. The array is borrowed from the shape's pool;
    `release_row_blur` gives it back once the mission is done with it.
    """
    out = grid_pool(count.shape, "row-blur", np.float64, 0.0).borrow()
    seen = grid_pool(count.shape, "row-seen", np.bool_, False)
    mark = seen.borrow()
    try:
        _row_blur(count, cells, wts, out, mark, 1.0)
    finally:
        seen.give_back(mark)
    return out


def release_row_blur(out: np.ndarray, cells: np.ndarray, wts: np.ndarray) -> None:
    """Zero the cells `row_blur(count, cells, wts)` wrote and give `out` back to its pool."""
    if out.ndim != 2 or out.shape == (1, 1):
        return
    seen = grid_pool(out.shape, "row-seen", np.bool_, False)
    mark = seen.borrow()
    try:
        _row_blur(np.zeros((1, 1), dtype=np.int32), cells, wts, out, mark, 0.0)
    finally:
        seen.give_back(mark)
    grid_pool(out.shape, "row-blur", np.float64, 0.0).give_back(out)


@njit(cache=True, nogil=True)
def _row_blur(count: np.ndarray, cells: np.ndarray, wts: np.ndarray, out: np.ndarray,
              seen: np.ndarray, scale: float) -> None:
    """Add the row blur into `out` (all 0 on entry), or with scale 0 zero what it wrote.

    `seen` must be all False on entry and is all False again on exit.
    """
    h, w = out.shape
    rad = (wts.shape[0] - 1) // 2
    buf = np.empty(2 * ((w + rad) // w + 3), dtype=np.int64)
    for i in range(cells.shape[0]):
        r, y = cells[i, 0], cells[i, 1]
        if seen[r, y]:
            continue
        seen[r, y] = True
        k = float(count[r, y]) if scale != 0.0 else 0.0
        for j in range(_preimages(y, w, rad, buf)):
            z = buf[j]
            for a in range(-rad, rad + 1):
                c = z - a
                if 0 <= c < w:
                    if scale == 0.0:
                        out[r, c] = 0.0
                    else:
                        out[r, c] += wts[a + rad] * k
    for i in range(cells.shape[0]):
        seen[cells[i, 0], cells[i, 1]] = False


@njit(cache=True, nogil=True)
def flow_at(free: np.ndarray, rowb: np.ndarray, r: int, c: int, wts: np.ndarray) -> float:
    """f_m(x): the row-blurred counts blurred along columns (reflect), 0 off F."""
    if not free[r, c]:
        return 0.0
    h = free.shape[0]
    rad = (wts.shape[0] - 1) // 2
    acc = 0.0
    if rad <= r < h - rad:
        for a in range(-rad, rad + 1):
            acc += wts[a + rad] * rowb[r + a, c]
    else:
        for a in range(-rad, rad + 1):
            acc += wts[a + rad] * rowb[_reflect(r + a, h), c]
    return acc


@njit(cache=True, nogil=True)
def flow_max_on(free: np.ndarray, rowb: np.ndarray, cells: np.ndarray, wts: np.ndarray) -> float:
    """max of f_m over the given cells (the guides' own cells: where the flow peaks)."""
    best = 0.0
    for i in range(cells.shape[0]):
        v = flow_at(free, rowb, cells[i, 0], cells[i, 1], wts)
        if v > best:
            best = v
    return best


@njit(cache=True, nogil=True)
def _preimages(y: int, n: int, rad: int, buf: np.ndarray) -> int:
    """The z in [-rad, n + rad) that reflect onto y (y + 2kn and 2kn - 1 - y), into buf."""
    if rad <= y < n - rad:  # an interior index is its own only preimage
        buf[0] = y
        return 1
    m = 0
    k_lo = (-rad - n) // (2 * n) - 1
    k_hi = (n + rad) // (2 * n) + 1
    for k in range(k_lo, k_hi + 1):
        for z in (y + 2 * k * n, 2 * k * n - 1 - y):
            if -rad <= z < n + rad and m < buf.shape[0]:
                buf[m] = z
                m += 1
    return m


@njit(cache=True, nogil=True)
def flow_weights(cells: np.ndarray, h: int, w: int, rad: int) -> np.ndarray:
    """Cumulative proposal weights of the (leg, cell) list: preimages per axis multiplied."""
    cum = np.empty(cells.shape[0], dtype=np.float64)
    bufr = np.empty(2 * ((h + rad) // h + 3), dtype=np.int64)
    bufc = np.empty(2 * ((w + rad) // w + 3), dtype=np.int64)
    acc = 0.0
    for i in range(cells.shape[0]):
        acc += float(_preimages(cells[i, 0], h, rad, bufr) * _preimages(cells[i, 1], w, rad,
                                                                          bufc))
        cum[i] = acc
    return cum


# ------------------------------------------------------------------------------ inspection


@njit(cache=True, nogil=True)
def pose_windows(free: np.ndarray, d2: np.ndarray, poses: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each free pose's kernel support: (cells (M, 2), cumulative kernel (M,), starts (P + 1,)).

    sigma_q = clip(0.8 C(q), 2, 6); the cells within 3 sigma_q of q that are 4-connected to q
    inside that disc-shaped window (blocked cells and walls cut it); kernel exp(-d^2 / 2 sigma^2).
    The cumulative kernel restarts at every pose, so a pose's mass is its last entry.
    """
    h, w = free.shape
    total = 0
    for i in range(poses.shape[0]):
        rad = int(np.floor(3.0 * min(max(0.8 * np.sqrt(float(d2[poses[i, 0], poses[i, 1]])),
                                           2.0), 6.0)))
        total += (2 * rad + 1) ** 2
    cells = np.empty((total, 2), dtype=np.int64)
    cum = np.empty(total, dtype=np.float64)
    starts = np.zeros(poses.shape[0] + 1, dtype=np.int64)
    n = 0
    for i in range(poses.shape[0]):
        qr, qc = poses[i, 0], poses[i, 1]
        starts[i] = n
        if not free[qr, qc]:
            starts[i + 1] = n
            continue
        sigma = min(max(0.8 * np.sqrt(float(d2[qr, qc])), 2.0), 6.0)
        reach = 3.0 * sigma
        rad = int(np.floor(reach))
        side = 2 * rad + 1
        seen = np.zeros((side, side), dtype=np.bool_)
        head = n
        cells[n, 0] = qr
        cells[n, 1] = qc
        seen[rad, rad] = True
        n += 1
        while head < n:
            r, c = cells[head, 0], cells[head, 1]
            head += 1
            for k in range(4):
                rr = r + (1 if k == 0 else (-1 if k == 1 else 0))
                cc = c + (1 if k == 2 else (-1 if k == 3 else 0))
                if rr < 0 or rr >= h or cc < 0 or cc >= w or not free[rr, cc]:
                    continue
                lr, lc = rr - qr + rad, cc - qc + rad
                if lr < 0 or lr >= side or lc < 0 or lc >= side or seen[lr, lc]:
                    continue
                dd = float((rr - qr) ** 2 + (cc - qc) ** 2)
                if dd > reach * reach:
                    continue
                seen[lr, lc] = True
                cells[n, 0] = rr
                cells[n, 1] = cc
                n += 1
        acc = 0.0
        for m in range(starts[i], n):
            dd = float((cells[m, 0] - qr) ** 2 + (cells[m, 1] - qc) ** 2)
            acc += np.exp(-dd / (2.0 * sigma * sigma))
            cum[m] = acc
        starts[i + 1] = n
    return cells[:n], cum[:n], starts


# ------------------------------------------------------------------------------ sampler


@njit(cache=True, nogil=True)
def _search(cum: np.ndarray, lo: int, hi: int, x: float) -> int:
    """First index i in [lo, hi) with cum[i] > x (hi - 1 if none)."""
    a, b = lo, hi - 1
    while a < b:
        mid = (a + b) // 2
        if cum[mid] > x:
            b = mid
        else:
            a = mid + 1
    return a


@njit(cache=True, nogil=True)
def draw(free: np.ndarray, d2: np.ndarray, comp_cum: np.ndarray, gp: np.ndarray,
         fcells: np.ndarray, fcum: np.ndarray, rowb: np.ndarray, wts: np.ndarray,
         wcum: np.ndarray, fmax: float, gamma: float,
         icells: np.ndarray, icum: np.ndarray, istarts: np.ndarray, pcum: np.ndarray,
         region: np.ndarray, use_region: bool, taken: np.ndarray, replace: bool,
         u: np.ndarray, out: np.ndarray, n_done: int, max_props: int
         ) -> tuple[int, int, int]:
    """Draw cells from the mixture p until `out` is full, the uniforms run out or the
    proposal cap is reached; returns (cells drawn, uniforms used, proposals made).

    Each proposal picks a component by comp_cum (uniform, geometry, flow, inspection) and draws
    from that field's PMF exactly: uniform free cells; geometry by rejection with acceptance
    g_raw <= 1; flow as a guide cell (weighted by its reflection preimages) plus a discrete
    Gaussian offset; inspection as a pose's kernel cell accepted with its suppression factor.
    Without replacement, a drawn cell is marked in `taken`, and taken cells are redrawn: this
    is successive sampling, numpy's `choice(replace=False, p=...)` distribution.
    """
    h, w = free.shape
    rad = (wts.shape[0] - 1) // 2
    bufr = np.empty(2 * ((h + rad) // h + 3), dtype=np.int64)
    bufc = np.empty(2 * ((w + rad) // w + 3), dtype=np.int64)
    ui = 0
    props = 0
    nu = u.shape[0]
    while n_done < out.shape[0] and ui + 6 <= nu and props < max_props:
        x = u[ui]
        ui += 1
        kind = 0 if x < comp_cum[0] else (1 if x < comp_cum[1] else (2 if x < comp_cum[2]
                                                                    else 3))
        # A component's own rejections retry inside it: the mixture weights must not be
        # reweighted by the components' acceptance rates.
        ok = False
        r = c = 0
        while not ok and ui + 5 <= nu and props < max_props:
            props += 1
            if kind == 0:
                r = int(u[ui] * h)
                c = int(u[ui + 1] * w)
                ui += 2
                ok = free[r, c]
            elif kind == 1:
                r = int(u[ui] * h)
                c = int(u[ui + 1] * w)
                a = u[ui + 2]
                ui += 3
                if not free[r, c]:
                    continue
                # the band bounds g_raw: skip the run widths when even the band falls short
                band = _band(float(d2[r, c]), gp)
                if band <= a:
                    continue
                ok = band * (gp[4] + (1.0 - gp[4]) * narrowness_at(free, r, c, gp[2], gp[3])) > a
            elif kind == 2:
                i = _search(fcum, 0, fcum.shape[0], u[ui] * fcum[-1])
                yr, yc = fcells[i, 0], fcells[i, 1]
                nr = _preimages(yr, h, rad, bufr)
                nc = _preimages(yc, w, rad, bufc)
                zr = bufr[min(int(u[ui + 1] * nr), nr - 1)]
                zc = bufc[min(int(u[ui + 2] * nc), nc - 1)]
                r = zr - (_search(wcum, 0, wcum.shape[0], u[ui + 3]) - rad)
                c = zc - (_search(wcum, 0, wcum.shape[0], u[ui + 4]) - rad)
                ui += 5
                ok = 0 <= r < h and 0 <= c < w and free[r, c]
            else:
                q = _search(pcum, 0, pcum.shape[0], u[ui] * pcum[-1])
                lo, hi = istarts[q], istarts[q + 1]
                m = _search(icum, lo, hi, u[ui + 1] * icum[hi - 1])
                a = u[ui + 2]
                ui += 3
                r, c = icells[m, 0], icells[m, 1]
                ok = fmax <= 0.0 or 1.0 - gamma * flow_at(free, rowb, r, c, wts) / fmax > a
        if not ok:
            break
        if use_region and not region[r, c]:
            continue
        if not replace:
            if taken[r, c]:
                continue
            taken[r, c] = True
        out[n_done, 0] = r
        out[n_done, 1] = c
        n_done += 1
    return n_done, ui, props
