"""Chunk planning: which cases of a spec form chunk k, computed from the spec's structure.

Cases that need different compiled programs (another value of a static parameter: scenario,
track spectrum, spalled member) never share a chunk: the cases are grouped by those (groups
in the order of their first case), each group cut into chunks of `chunk_size` in case order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ._schema import parse_key


class ChunkPlan:
    """Chunk k -> case indices, without a case list for a grid.

    For a grid, a group (one value of every static axis) is the sub-grid of the other axes;
    its members in case order are that sub-grid in C order, so chunk k's cases follow from
    k by index arithmetic. A list is grouped explicitly (it is in memory anyway).
    """

    def __init__(self, spec):
        self.size = spec.settings.chunk_size
        self.lists = None
        if spec.mode == "grid":
            self.shape = tuple(len(v) for _, v in spec.axes)
            self.static_axes = [i for i, (k, _) in enumerate(spec.axes) if parse_key(k)[0].static]
            self.other_axes = [i for i in range(len(self.shape)) if i not in self.static_axes]
            self.per_group = math.prod(self.shape[i] for i in self.other_axes)
            self.per_chunk_group = -(-self.per_group // self.size)
            self.n_chunks = math.prod(self.shape[i] for i in self.static_axes) * self.per_chunk_group
            self.lanes = min(self.size, self.per_group)
            return
        static = [k for k, _ in spec.case_list[0] if parse_key(k)[0].static]
        groups: dict[tuple, list[int]] = {}
        for i, c in enumerate(spec.case_list):
            groups.setdefault(tuple(dict(c)[k] for k in static), []).append(i)
        self.lists, self.group_of = [], []
        for g, m in enumerate(groups.values()):
            for j in range(0, len(m), self.size):
                self.lists.append(tuple(m[j : j + self.size]))
                self.group_of.append(g)
        self.n_chunks = len(self.lists)
        self.lanes = max(len(c) for c in self.lists)

    def group_chunks(self, k: int) -> Sequence[int]:
        """The chunks whose cases share chunk `k`'s compiled program, `k` included."""
        if self.lists is not None:
            return [c for c, g in enumerate(self.group_of) if g == self.group_of[k]]
        g = k // self.per_chunk_group
        return range(g * self.per_chunk_group, (g + 1) * self.per_chunk_group)

    def chunk(self, k: int) -> tuple[int, ...]:
        """The case indices of chunk `k`, in case order."""
        if not 0 <= k < self.n_chunks:
            raise IndexError(f"chunk {k} out of range 0..{self.n_chunks - 1}")
        if self.lists is not None:
            return self.lists[k]
        g, j = divmod(k, self.per_chunk_group)
        members = np.arange(j * self.size, min((j + 1) * self.size, self.per_group), dtype=np.int64)
        full = [None] * len(self.shape)
        static_idx = np.unravel_index(g, tuple(self.shape[i] for i in self.static_axes)) if self.static_axes else ()
        for a, v in zip(self.static_axes, static_idx, strict=True):
            full[a] = np.full(len(members), v, dtype=np.int64)
        other_idx = np.unravel_index(members, tuple(self.shape[i] for i in self.other_axes)) if self.other_axes else ()
        for a, v in zip(self.other_axes, other_idx, strict=True):
            full[a] = np.asarray(v, dtype=np.int64)
        return tuple(int(i) for i in np.ravel_multi_index(full, self.shape))

    def assignment(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(chunk (n,), row in the chunk's file (n,)) of every case: the inverse of `chunk`,
        all cases at once (for reading a store; a grid's by index arithmetic)."""
        if self.lists is not None:
            chunk_of, row_of = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
            for k, members in enumerate(self.lists):
                chunk_of[list(members)], row_of[list(members)] = k, np.arange(len(members))
            return chunk_of, row_of
        idx = np.unravel_index(np.arange(n, dtype=np.int64), self.shape)
        flat = lambda axes: np.ravel_multi_index([idx[i] for i in axes], [self.shape[i] for i in axes]) if axes else 0
        member = flat(self.other_axes) + np.zeros(n, dtype=np.int64)
        return flat(self.static_axes) * self.per_chunk_group + member // self.size, member % self.size

