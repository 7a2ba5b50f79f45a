"""The free cells of a grid as a graph for Dijkstra (scipy's csgraph): eight neighbours, a
diagonal step only where both cells beside it are free too (it passes them at their shared
corner), each step weighted by its length times the mean of its two cells' cost factors."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix


@dataclass(frozen=True)
class CellGraph:
    graph: csr_matrix              # undirected: each edge once
    index: NDArray[np.int64]       # per cell, its node (−1: not free)
    rows: NDArray[np.intp]         # per node, its cell
    cols: NDArray[np.intp]


def free_cell_graph(free: NDArray[np.bool_], resolution: float,
                    factor: NDArray[np.float64] | None = None) -> CellGraph:
    """The graph of the ``free`` cells; ``factor`` (per cell, ≥ 1) scales a step's length."""
    height, width = free.shape
    index = np.full(free.shape, -1, dtype=np.int64)
    rows, cols = np.nonzero(free)
    index[rows, cols] = np.arange(len(rows))
    sources, targets, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):   # each undirected edge once
        r2, c2 = rows + dr, cols + dc
        inside = (r2 < height) & (c2 >= 0) & (c2 < width)
        inside[inside] = free[r2[inside], c2[inside]]
        if dr and dc:
            inside[inside] = free[rows[inside], c2[inside]] & free[r2[inside], cols[inside]]
        a_rows, a_cols, b_rows, b_cols = rows[inside], cols[inside], r2[inside], c2[inside]
        sources.append(index[a_rows, a_cols])
        targets.append(index[b_rows, b_cols])
        step = resolution * math.hypot(dr, dc)
        if factor is None:
            weights.append(np.full(len(a_rows), step))
        else:
            weights.append(step * 0.5 * (factor[a_rows, a_cols] + factor[b_rows, b_cols]))
    n = len(rows)
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(sources),
                                                  np.concatenate(targets))), shape=(n, n))
    return CellGraph(graph.tocsr(), index, rows, cols)
