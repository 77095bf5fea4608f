"""Small compiled kernels for roadmap planners: distances and graph components.

Roadmaps here hold at most a few hundred nodes, so exact brute force in compiled code beats
building a KD-tree or a sparse matrix for every call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mira.planners.geometry.collision import segment_free


@njit(cache=True, nogil=True)
def nearest(points: np.ndarray, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance to and index of the nearest node (n, 2) for each point (K, 2).

    Ties keep the first node; with no nodes the distance is inf and the index -1.
    """
    k = points.shape[0]
    dist = np.full(k, np.inf)
    idx = np.full(k, -1, dtype=np.int64)
    for i in range(k):
        best = np.inf
        for j in range(nodes.shape[0]):
            dr = points[i, 0] - nodes[j, 0]
            dc = points[i, 1] - nodes[j, 1]
            d = dr * dr + dc * dc
            if d < best:
                best = d
                idx[i] = j
        dist[i] = np.sqrt(best)
    return dist, idx


@njit(cache=True, nogil=True)
def nearest_distance(points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point (K, 2) to its nearest node (n, 2); inf if n = 0."""
    return nearest(points, nodes)[0]


@njit(cache=True, nogil=True)
def nearest_index(points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Index of the nearest node (n, 2) to each point (K, 2) (first on ties); -1 if n = 0."""
    return nearest(points, nodes)[1]


@njit(cache=True, nogil=True)
def polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Exact distance from each point (K, 2) to a polyline (m, 2); inf for an empty polyline."""
    k = points.shape[0]
    m = poly.shape[0]
    out = np.full(k, np.inf)
    for i in range(k):
        px = points[i, 0]
        py = points[i, 1]
        best = np.inf
        if m == 1:
            dx = px - poly[0, 0]
            dy = py - poly[0, 1]
            best = dx * dx + dy * dy
        for s in range(m - 1):
            ax = poly[s, 0]
            ay = poly[s, 1]
            dx = poly[s + 1, 0] - ax
            dy = poly[s + 1, 1] - ay
            len2 = dx * dx + dy * dy
            t = 0.0
            if len2 > 0.0:
                t = ((px - ax) * dx + (py - ay) * dy) / len2
                t = min(1.0, max(0.0, t))
            ex = px - (ax + t * dx)
            ey = py - (ay + t * dy)
            d = ex * ex + ey * ey
            if d < best:
                best = d
        out[i] = np.sqrt(best)
    return out


@njit(cache=True, nogil=True)
def _find(parent: np.ndarray, x: int) -> int:
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@njit(cache=True, nogil=True)
def component_labels(n: int, edges: np.ndarray) -> np.ndarray:
    """Connected-component label of each of n nodes (labels 0.. in order of first node)."""
    parent = np.arange(n)
    for e in range(edges.shape[0]):
        a = _find(parent, edges[e, 0])
        b = _find(parent, edges[e, 1])
        if a != b:
            if a < b:
                parent[b] = a
            else:
                parent[a] = b
    labels = np.full(n, -1, dtype=np.int64)
    nxt = 0
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        r = _find(parent, i)
        if labels[r] < 0:
            labels[r] = nxt
            nxt += 1
        out[i] = labels[r]
    return out


@njit(cache=True, nogil=True)
def add_cells(at: np.ndarray, cells: np.ndarray, alive: np.ndarray, n: int, new: np.ndarray
              ) -> tuple[np.ndarray, int]:
    """Append the cells of `new` not yet resident (first occurrence, in input order).

    `at` (H, W) maps a cell to its node (-1: none), `cells`/`alive` are the node buffers with
    room for every new cell. Returns each input's node index and the new node count.
    """
    ids = np.empty(new.shape[0], dtype=np.int64)
    h, w = at.shape
    flat = at.reshape(-1)
    for i in range(new.shape[0]):
        if not (0 <= new[i, 0] < h and 0 <= new[i, 1] < w):
            raise IndexError("node cell outside the grid")
        key = new[i, 0] * w + new[i, 1]
        j = flat[key]
        if j < 0:
            j = n
            flat[key] = j
            cells[j, 0] = new[i, 0]
            cells[j, 1] = new[i, 1]
            alive[j] = True
            n += 1
        ids[i] = j
    return ids, n


@njit(cache=True, nogil=True)
def snap_cells(free: np.ndarray, clearance: np.ndarray, pos: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Round, clip into the grid, then move each position to the max-clearance free cell of its
    3x3 (ties: lowest row-major index); keep[i] is False when that 3x3 has no free cell."""
    h, w = free.shape
    k = pos.shape[0]
    out = np.zeros((k, 2), dtype=np.int64)
    keep = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        r0 = min(max(int(np.rint(pos[i, 0])), 0), h - 1)
        c0 = min(max(int(np.rint(pos[i, 1])), 0), w - 1)
        best = -1.0
        br = r0
        bc = c0
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r = r0 + dr
                c = c0 + dc
                if 0 <= r < h and 0 <= c < w and free[r, c] and clearance[r, c] > best:
                    best = clearance[r, c]
                    br = r
                    bc = c
        out[i, 0] = br
        out[i, 1] = bc
        keep[i] = best >= 0.0
    return out, keep


@njit(cache=True, nogil=True)
def cumulative_arc(guide: np.ndarray) -> np.ndarray:
    """Arc length at each polyline vertex (first is 0)."""
    m = guide.shape[0]
    out = np.zeros(m)
    for i in range(1, m):
        dr = guide[i, 0] - guide[i - 1, 0]
        dc = guide[i, 1] - guide[i - 1, 1]
        out[i] = out[i - 1] + np.sqrt(dr * dr + dc * dc)
    return out


@njit(cache=True, nogil=True)
def points_at_arc(guide: np.ndarray, cum: np.ndarray, arc: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Positions and unit normals of a polyline at arc lengths (clipped to [0, L])."""
    k = arc.shape[0]
    m = guide.shape[0]
    pos = np.zeros((k, 2))
    normal = np.zeros((k, 2))
    total = cum[m - 1]
    for i in range(k):
        a = min(max(arc[i], 0.0), total)
        if m == 1:
            pos[i, 0] = guide[0, 0]
            pos[i, 1] = guide[0, 1]
            continue
        s = np.searchsorted(cum, a, side="right") - 1
        s = min(max(s, 0), m - 2)
        dr = guide[s + 1, 0] - guide[s, 0]
        dc = guide[s + 1, 1] - guide[s, 1]
        seglen = cum[s + 1] - cum[s]
        frac = (a - cum[s]) / seglen
        pos[i, 0] = guide[s, 0] + frac * dr
        pos[i, 1] = guide[s, 1] + frac * dc
        normal[i, 0] = -dc / seglen
        normal[i, 1] = dr / seglen
    return pos, normal


@njit(cache=True, nogil=True)
def project_arc(guide: np.ndarray, cum: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc length of the closest polyline point to each point, made non-decreasing."""
    k = points.shape[0]
    m = guide.shape[0]
    out = np.zeros(k)
    if m < 2:
        return out
    run = -np.inf
    for i in range(k):
        px = points[i, 0]
        py = points[i, 1]
        best = np.inf
        best_arc = 0.0
        for s in range(m - 1):
            ax = guide[s, 0]
            ay = guide[s, 1]
            dx = guide[s + 1, 0] - ax
            dy = guide[s + 1, 1] - ay
            len2 = dx * dx + dy * dy
            t = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / len2))
            ex = px - (ax + t * dx)
            ey = py - (ay + t * dy)
            d = ex * ex + ey * ey
            if d < best:
                best = d
                best_arc = cum[s] + t * np.sqrt(len2)
        run = max(run, best_arc)
        out[i] = run
    return out


@njit(cache=True, nogil=True)
def incremental_knn_pairs(old_pts: np.ndarray, old_idx: np.ndarray, new_pts: np.ndarray,
                          new_idx: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Pairs linking each new node j to its k[j] nearest among the old nodes and new[:j].

    Ties keep the earlier candidate (old nodes in order, then earlier new nodes), the order a
    stable sort of the candidate distances gives.
    """
    b = new_pts.shape[0]
    n = old_pts.shape[0]
    total = 0
    for j in range(b):
        total += min(k[j], n + j)
    out = np.empty((total, 2), dtype=np.int64)
    pos = 0
    for j in range(b):
        kk = min(k[j], n + j)
        best_d = np.full(kk, np.inf)
        best_i = np.full(kk, -1, dtype=np.int64)
        for c in range(n + j):
            if c < n:
                dr = old_pts[c, 0] - new_pts[j, 0]
                dc = old_pts[c, 1] - new_pts[j, 1]
                cand = old_idx[c]
            else:
                dr = new_pts[c - n, 0] - new_pts[j, 0]
                dc = new_pts[c - n, 1] - new_pts[j, 1]
                cand = new_idx[c - n]
            if cand == new_idx[j]:
                continue
            d = dr * dr + dc * dc
            if kk == 0 or d >= best_d[kk - 1]:
                continue
            m = kk - 1
            while m > 0 and best_d[m - 1] > d:
                best_d[m] = best_d[m - 1]
                best_i[m] = best_i[m - 1]
                m -= 1
            best_d[m] = d
            best_i[m] = cand
        for m in range(kk):
            if best_i[m] >= 0:
                out[pos, 0] = new_idx[j]
                out[pos, 1] = best_i[m]
                pos += 1
    return out[:pos]


@njit(cache=True, nogil=True)
def check_new_pairs(free: np.ndarray, cells: np.ndarray, pairs: np.ndarray, tested: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, int]:
    """Collision-check the distinct unordered pairs not yet in `tested` (sorted lo << 32 | hi).

    Returns (tested with the fresh keys merged in, the free pairs as (lo, hi) rows in key
    order, number of checks made). Self-pairs are ignored.
    """
    n = pairs.shape[0]
    keys = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        a, b = pairs[i, 0], pairs[i, 1]
        if a == b:
            continue
        lo, hi = (a, b) if a < b else (b, a)
        keys[m] = (lo << 32) | hi
        m += 1
    keys = np.sort(keys[:m])
    fresh = np.empty(m, dtype=np.int64)
    nf = 0
    for i in range(m):
        k = keys[i]
        if i > 0 and k == keys[i - 1]:
            continue
        j = np.searchsorted(tested, k)
        if j < tested.shape[0] and tested[j] == k:
            continue
        fresh[nf] = k
        nf += 1
    merged = np.empty(tested.shape[0] + nf, dtype=np.int64)
    i = j = o = 0
    while i < tested.shape[0] or j < nf:
        if j >= nf or (i < tested.shape[0] and tested[i] < fresh[j]):
            merged[o] = tested[i]
            i += 1
        else:
            merged[o] = fresh[j]
            j += 1
        o += 1
    edges = np.empty((nf, 2), dtype=np.int64)
    ne = 0
    for i in range(nf):
        lo = fresh[i] >> 32
        hi = fresh[i] & 0xFFFFFFFF
        if segment_free(free, cells[lo, 0], cells[lo, 1], cells[hi, 0], cells[hi, 1]):
            edges[ne, 0] = lo
            edges[ne, 1] = hi
            ne += 1
    return merged, edges[:ne], nf


@njit(cache=True, nogil=True)
def build_csr(n: int, edges: np.ndarray, cells: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Symmetric CSR (indptr, neighbours sorted ascending, Euclidean weights) of an edge list."""
    deg = np.zeros(n + 1, dtype=np.int64)
    for e in range(edges.shape[0]):
        deg[edges[e, 0] + 1] += 1
        deg[edges[e, 1] + 1] += 1
    for i in range(n):
        deg[i + 1] += deg[i]
    indptr = deg.copy()
    fill = deg[:n].copy()
    nb = np.empty(2 * edges.shape[0], dtype=np.int64)
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        nb[fill[a]] = b
        fill[a] += 1
        nb[fill[b]] = a
        fill[b] += 1
    wt = np.empty(2 * edges.shape[0], dtype=np.float64)
    for v in range(n):
        lo, hi = indptr[v], indptr[v + 1]
        for i in range(lo + 1, hi):  # insertion sort: degrees are small
            x = nb[i]
            j = i - 1
            while j >= lo and nb[j] > x:
                nb[j + 1] = nb[j]
                j -= 1
            nb[j + 1] = x
        for i in range(lo, hi):
            dr = float(cells[v, 0] - cells[nb[i], 0])
            dc = float(cells[v, 1] - cells[nb[i], 1])
            wt[i] = np.sqrt(dr * dr + dc * dc)
    return indptr, nb, wt


@njit(cache=True, nogil=True)
def support_stats(samples: np.ndarray, nodes: np.ndarray, h: float, rho_s: float, cap: float,
                  q: float) -> tuple[np.ndarray, float, float, float]:
    """Per-sample dn(u)/h and (S, Uf, quantile_q): the support terms of the diagnosis.

    The quantile is numpy's default ('linear'); all three are 0 without samples and the
    quantile is inf when a sample has no node at all.
    """
    k = samples.shape[0]
    delta = nearest_distance(samples, nodes) / h
    if k == 0:
        return delta, 0.0, 0.0, 0.0
    s = 0.0
    unsup = 0
    finite = True
    for i in range(k):
        s += min(delta[i], cap)
        if delta[i] > rho_s:
            unsup += 1
        if not np.isfinite(delta[i]):
            finite = False
    quant = np.inf
    if finite:
        srt = np.sort(delta)
        pos = q * (k - 1)
        lo = int(np.floor(pos))
        hi = min(lo + 1, k - 1)
        quant = srt[lo] + (srt[hi] - srt[lo]) * (pos - lo)
    return delta, s / k, unsup / k, quant


@njit(cache=True, nogil=True)
def _key_in(sorted_keys: np.ndarray, key: int) -> bool:
    j = np.searchsorted(sorted_keys, key)
    return j < sorted_keys.shape[0] and sorted_keys[j] == key


@njit(cache=True, nogil=True)
def _slot(table: np.ndarray, key: int) -> int:
    """Open-addressing slot of `key` in `table` (power-of-two size, -1 = empty)."""
    mask = table.shape[0] - 1
    h = (key * -7046029254386353131) >> 17  # Fibonacci hashing, wrapping int64
    j = h & mask
    while table[j] != -1 and table[j] != key:
        j = (j + 1) & mask
    return j


@njit(cache=True, nogil=True)
def accepted_knn_connect(free: np.ndarray, cells: np.ndarray, sources: np.ndarray,
                         k: np.ndarray, cand: np.ndarray, cand_count: np.ndarray,
                         tested: np.ndarray, live: np.ndarray, max_scan: int
                         ) -> tuple[np.ndarray, np.ndarray, int]:
    """k *accepted* neighbours: each source, in order, walks its candidates nearest first and
    stops once k[i] of them are joined by a free segment (or `max_scan` were examined, or none
    is left; max_scan <= 0: no limit).

    Source i's candidates are `cand[:cand_count[i]]` (node indices; itself skipped), so the
    build passes every resident node and one-at-a-time insertion passes the nodes resident
    before the batch plus the batch's earlier members. A pair already tested (`tested`,
    sorted keys lo << 32 | hi) is not checked again: it counts as accepted when it is a live
    edge (`live`, sorted keys) and as rejected otherwise; pairs tested during the call are
    remembered the same way. Distance ties keep the candidate order (a stable sort).
    Returns (the fresh tested keys, sorted; the new free pairs as (lo, hi) rows; checks made).
    """
    ns = sources.shape[0]
    size = 256
    table = np.full(size, -1, dtype=np.int64)
    value = np.zeros(size, dtype=np.bool_)
    fresh = np.empty(size, dtype=np.int64)
    nf = 0
    checks = 0
    for i in range(ns):
        v = sources[i]
        m = cand_count[i]
        if m == 0 or k[i] <= 0:
            continue
        d = np.empty(m)
        for c in range(m):
            dr = float(cells[cand[c], 0] - cells[v, 0])
            dc = float(cells[cand[c], 1] - cells[v, 1])
            d[c] = dr * dr + dc * dc
        order = np.argsort(d, kind="mergesort")
        got = 0
        seen = 0
        for o in range(m):
            u = cand[order[o]]
            if u == v:
                continue
            if max_scan > 0 and seen >= max_scan:
                break
            seen += 1
            lo, hi = (u, v) if u < v else (v, u)
            key = (lo << 32) | hi
            if _key_in(tested, key):
                ok = _key_in(live, key)
            else:
                j = _slot(table, key)
                if table[j] == key:
                    ok = value[j]
                else:
                    ok = segment_free(free, cells[lo, 0], cells[lo, 1], cells[hi, 0],
                                      cells[hi, 1])
                    checks += 1
                    table[j] = key
                    value[j] = ok
                    fresh[nf] = key
                    nf += 1
                    if 2 * nf >= size:  # keep the load below 1/2: rehash into double size
                        size *= 2
                        t2 = np.full(size, -1, dtype=np.int64)
                        v2 = np.zeros(size, dtype=np.bool_)
                        for f in range(nf):
                            s2 = _slot(t2, fresh[f])
                            t2[s2] = fresh[f]
                            v2[s2] = value[_slot(table, fresh[f])]
                        table, value = t2, v2
                        f2 = np.empty(size, dtype=np.int64)
                        f2[:nf] = fresh[:nf]
                        fresh = f2
            if ok:
                got += 1
                if got >= k[i]:
                    break
    keys = np.sort(fresh[:nf])
    oks = np.empty(nf, dtype=np.bool_)
    ne = 0
    for f in range(nf):
        oks[f] = value[_slot(table, keys[f])]
        if oks[f]:
            ne += 1
    edges = np.empty((ne, 2), dtype=np.int64)
    e = 0
    for f in range(nf):
        if oks[f]:
            edges[e, 0] = keys[f] >> 32
            edges[e, 1] = keys[f] & 0xFFFFFFFF
            e += 1
    return keys, edges, checks
