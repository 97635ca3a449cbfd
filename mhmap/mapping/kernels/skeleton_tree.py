"""The skeleton's pixel tree on arrays (section 7.2.2, Algorithm 9 step 3; section 6.3.1).

numba kernels for what :mod:`mhmap.mapping.skeleton` did with networkx: the minimum spanning
tree of the 8-connected skeleton pixels, the pruning of short leaf spurs and the cutting of the
tree into chains between key nodes. Each has a networkx twin of the same name in
:mod:`mhmap.mapping.kernels_ref`; the results are the same, order included (tests check it).

Conventions (those of the networkx graphs they replace):

* Pixels are numbered 0..n−1 in row-major order. ``nb`` (n, 4) holds each pixel's E, S, SE and
  SW neighbours (−1: none); the pixel graph's edges are these, pixel by pixel in row-major
  order and in that step order (the order networkx's ``G.edges`` gives back).
* The spanning tree is Kruskal's as ``nx.minimum_spanning_tree`` runs it: the edges stably
  sorted by weight (every axis step before every diagonal one, each in edge order), an edge
  accepted when its ends are not yet joined.
* A tree is ``adj`` (n, w) int64, ``adjw`` (n, w) float64 and ``deg`` (n,) int64: node i's
  neighbours in the order their edges were added (networkx's adjacency order), the edge weights
  beside them, −1 / 0 past ``deg[i]``; ``alive`` (n,) bool marks the nodes still in the tree.
  Node order is index order; removing a node keeps the order of the rest (as networkx does).
* No recursion: numba's cached recursive functions crash on reload.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _find(parent, i):
    """The root of ``i`` in a union-find forest, halving the path on the way."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def mst_edges(nb):
    """Kruskal's spanning forest of the pixel graph ``nb`` (see the module doc): the accepted
    edges (m, 2) int64 (pixel, neighbour) and their steps (m,) int64 (0..3: E, S, SE, SW), in
    the order they were accepted. m = n − 1 when the pixel graph is connected."""
    n = nb.shape[0]
    parent = np.arange(n)
    out = np.empty((max(n - 1, 0), 2), np.int64)
    step = np.empty(max(n - 1, 0), np.int64)
    m = 0
    for diag in range(2):              # the axis steps (weight cell) first, then the diagonals
        for k in range(n):
            for s in range(2 * diag, 2 * diag + 2):
                j = nb[k, s]
                if j < 0:
                    continue
                a = _find(parent, k)
                b = _find(parent, j)
                if a != b:
                    parent[b] = a
                    out[m, 0] = k
                    out[m, 1] = j
                    step[m] = s
                    m += 1
    return out[:m], step[:m]


@njit(cache=True)
def tree_adjacency(n, edges, weights, width):
    """The tree of ``n`` nodes with ``edges`` (m, 2) of ``weights`` (m,) added in that order:
    ``adj``, ``adjw``, ``deg`` (module doc), ``width`` neighbour slots a node."""
    adj = np.full((n, width), -1, np.int64)
    adjw = np.zeros((n, width), np.float64)
    deg = np.zeros(n, np.int64)
    for e in range(edges.shape[0]):
        u = edges[e, 0]
        v = edges[e, 1]
        adj[u, deg[u]] = v
        adjw[u, deg[u]] = weights[e]
        deg[u] += 1
        adj[v, deg[v]] = u
        adjw[v, deg[v]] = weights[e]
        deg[v] += 1
    return adj, adjw, deg


@njit(cache=True)
def _next(adj, prev, cur):
    """The slot of ``cur``'s neighbour that is not ``prev`` (``cur`` has degree 2)."""
    return 1 if adj[cur, 0] == prev else 0


@njit(cache=True)
def _spur(adj, adjw, deg, leaf):
    """Walk from ``leaf`` along degree-2 nodes: the chain's end and its length (the weights
    added in walk order, as ``sum`` adds them)."""
    prev = leaf
    cur = adj[leaf, 0]
    length = 0.0 + adjw[leaf, 0]
    while deg[cur] == 2:
        s = _next(adj, prev, cur)
        length += adjw[cur, s]
        prev, cur = cur, adj[cur, s]
    return cur, length


@njit(cache=True)
def _remove_node(adj, adjw, deg, alive, v):
    """Take ``v`` out of the tree; its neighbours keep the order of their other neighbours."""
    for s in range(deg[v]):
        u = adj[v, s]
        t = 0
        while adj[u, t] != v:
            t += 1
        for q in range(t, deg[u] - 1):
            adj[u, q] = adj[u, q + 1]
            adjw[u, q] = adjw[u, q + 1]
        deg[u] -= 1
        adj[u, deg[u]] = -1
        adjw[u, deg[u]] = 0.0
    for s in range(deg[v]):
        adj[v, s] = -1
        adjw[v, s] = 0.0
    deg[v] = 0
    alive[v] = False


@njit(cache=True)
def _graph_copy_order(adj, adjw, deg):
    """Reorder every adjacency list in place as ``nx.Graph.copy`` does (it adds the edges node
    by node, each node's neighbours in order, so an edge lands in both lists when first met):
    node i's neighbours that come before it, in node order, then those after it, in their
    order."""
    n = deg.shape[0]
    width = adj.shape[1]
    tmp = np.empty(width, np.int64)
    tmpw = np.empty(width, np.float64)
    for i in range(n):
        k = 0
        for s in range(deg[i]):          # the earlier neighbours, sorted (insertion sort)
            j = adj[i, s]
            if j < i:
                q = k
                while q > 0 and tmp[q - 1] > j:
                    tmp[q] = tmp[q - 1]
                    tmpw[q] = tmpw[q - 1]
                    q -= 1
                tmp[q] = j
                tmpw[q] = adjw[i, s]
                k += 1
        for s in range(deg[i]):
            if adj[i, s] > i:
                tmp[k] = adj[i, s]
                tmpw[k] = adjw[i, s]
                k += 1
        for s in range(deg[i]):
            adj[i, s] = tmp[s]
            adjw[i, s] = tmpw[s]


@njit(cache=True)
def prune_spurs(adj, adjw, deg, alive, min_branch):
    """Remove leaf branches shorter than ``min_branch`` (from a leaf to a node of degree ≥ 3),
    one at a time, shortest first (the first leaf in node order among equal lengths), until none
    is left. Works on copies, whose adjacency is first put in the order of a networkx copy of
    the tree (the reference prunes ``t.copy()``); returns (adj, adjw, deg, alive)."""
    adj = adj.copy()
    adjw = adjw.copy()
    deg = deg.copy()
    alive = alive.copy()
    _graph_copy_order(adj, adjw, deg)
    n = deg.shape[0]
    while True:
        best = -1
        best_len = np.inf
        for leaf in range(n):
            if not alive[leaf] or deg[leaf] != 1:
                continue
            end, length = _spur(adj, adjw, deg, leaf)
            if deg[end] >= 3 and length < min_branch and length < best_len:
                best = leaf
                best_len = length
        if best < 0:
            return adj, adjw, deg, alive
        # the chain's nodes but its end, walked before anything is removed
        path = np.empty(n, np.int64)
        k = 0
        prev = best
        cur = adj[best, 0]
        path[k] = best
        k += 1
        while deg[cur] == 2:
            path[k] = cur
            k += 1
            s = _next(adj, prev, cur)
            prev, cur = cur, adj[cur, s]
        for i in range(k):
            _remove_node(adj, adjw, deg, alive, path[i])


@njit(cache=True)
def tree_chains(adj, deg, alive):
    """The key nodes (alive, degree ≠ 2, in node order) and the chains between them: for every
    key node in order and every neighbour in adjacency order, the walk along degree-2 nodes to
    the next key node, kept the first time it is met (from its end earlier in node order).
    Returns (key (k,), nodes (total,), offsets (p + 1,)): chain c is
    ``nodes[offsets[c]:offsets[c + 1]]``."""
    n = deg.shape[0]
    nkey = 0
    for i in range(n):
        if alive[i] and deg[i] != 2:
            nkey += 1
    key = np.empty(nkey, np.int64)
    k = 0
    for i in range(n):
        if alive[i] and deg[i] != 2:
            key[k] = i
            k += 1
    nodes = np.empty(3 * n + 2, np.int64)
    offsets = np.empty(n + 2, np.int64)
    offsets[0] = 0
    p = 0
    m = 0
    for a in range(nkey):
        start = key[a]
        for s in range(deg[start]):
            # walk and write; keep the chain only if its end comes later in node order
            nodes[m] = start
            prev = start
            cur = adj[start, s]
            e = m + 1
            nodes[e] = cur
            e += 1
            while deg[cur] == 2:
                t = _next(adj, prev, cur)
                prev, cur = cur, adj[cur, t]
                nodes[e] = cur
                e += 1
            if cur < start:
                continue
            m = e
            p += 1
            offsets[p] = m
    return key, nodes[:m], offsets[:p + 1]
