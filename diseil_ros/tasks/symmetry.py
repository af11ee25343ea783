"""The eight symmetries of a square grid (rotations and reflections, the dihedral group
D4) acting on agent-centred views and on grid moves, for data augmentation: a
demonstration seen turned or mirrored is another valid demonstration, its moves turned
or mirrored with it.
"""
from __future__ import annotations

import numpy as np


def transform_view(views: np.ndarray, k: int, flip: bool) -> np.ndarray:
    """(N, C, V, V) views mirrored left-right (``flip``), then turned ``k`` quarter turns
    counter-clockwise, about the centre cell."""
    out = np.flip(views, axis=-1) if flip else views
    return np.rot90(out, k=k, axes=(-2, -1))


def transform_move(move: np.ndarray, k: int, flip: bool) -> np.ndarray:
    """A (row, col) offset under the same symmetry as ``transform_view``: mirroring
    negates the column; a counter-clockwise quarter turn of an array takes the offset
    (r, c) to (-c, r)."""
    r, c = int(move[0]), int(-move[1] if flip else move[1])
    for _ in range(k % 4):
        r, c = -c, r
    return np.array([r, c])


def action_maps(moves: np.ndarray) -> list[tuple[int, bool, np.ndarray]]:
    """For each of the 8 symmetries, (k, flip, new action of each action)."""
    out = []
    for flip in (False, True):
        for k in range(4):
            mapped = [transform_move(m, k, flip) for m in moves]
            table = np.array([int(np.flatnonzero((moves == m).all(axis=1))[0]) for m in mapped])
            out.append((k, flip, table))
    return out


def dihedral_copies(views: np.ndarray, actions: np.ndarray, moves: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The 8 symmetric copies of (views (N, C, V, V), actions (N,)), identity first:
    ((8N, C, V, V), (8N,))."""
    views_out, actions_out = [], []
    acts = np.asarray(actions, np.int64)
    for k, flip, table in action_maps(moves):
        views_out.append(np.ascontiguousarray(transform_view(views, k, flip)))
        actions_out.append(table[acts])
    return np.concatenate(views_out), np.concatenate(actions_out)
