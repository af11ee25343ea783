"""The symbolic part of eq:verify: V_K(xi) = workspace AND reachable AND valid-path.

The checks are read from the store's Workspace nodes, so what a prompt says and what the
checker enforces come from one document. Each check returns None or a reason that is fed
back to the prescriber.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from diseil_ros.constraints.store import ConstraintStore



def free_neighbours(cell: tuple[int, int], rows: int, cols: int,
                    blocked: set[tuple[int, int]]) -> list[tuple[int, int]]:
    """The cells one 4-connected move from ``cell`` inside the grid and not blocked, in the
    fixed order up, down, left, right."""
    out = []
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        nxt = (cell[0] + dr, cell[1] + dc)
        if 0 <= nxt[0] < rows and 0 <= nxt[1] < cols and nxt not in blocked:
            out.append(nxt)
    return out


def bfs_path(rows: int, cols: int, blocked: set[tuple[int, int]], start: tuple[int, int],
             goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Shortest 4-connected path from start to goal avoiding ``blocked``, or None.

    Neighbours are expanded in the fixed order up, down, left, right, so the path is
    deterministic.
    """
    if start == goal:
        return [start]
    parent: dict[tuple[int, int], tuple[int, int] | None] = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        for nxt in free_neighbours(cell, rows, cols, blocked):
            if nxt in parent:
                continue
            parent[nxt] = cell
            if nxt == goal:
                path = [nxt]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])  # type: ignore[arg-type]
                return path[::-1]
            queue.append(nxt)
    return None


def bfs_distances(rows: int, cols: int, blocked: set[tuple[int, int]],
                  goal: tuple[int, int]) -> dict[tuple[int, int], int]:
    """Shortest 4-connected path length from every reachable free cell to ``goal``."""
    distance = {goal: 0}
    queue = deque([goal])
    while queue:
        cell = queue.popleft()
        for nxt in free_neighbours(cell, rows, cols, blocked):
            if nxt not in distance:
                distance[nxt] = distance[cell] + 1
                queue.append(nxt)
    return distance


def polygon_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance from a point to a convex polygon (n, 2), 0 inside it."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    t = np.clip(((point - a) * edge).sum(1) / (edge * edge).sum(1), 0.0, 1.0)
    nearest = float(np.min(np.linalg.norm(a + edge * t[:, None] - point, axis=1)))
    cross = edge[:, 0] * (point[1] - a[:, 1]) - edge[:, 1] * (point[0] - a[:, 0])
    inside = bool((cross >= 0).all() or (cross <= 0).all())
    return 0.0 if inside else nearest


class SymbolicChecker:
    """V_K for one task's store."""

    def __init__(self, store: ConstraintStore) -> None:
        self.store = store
        self.kind = store.metadata.config_kind
        self.fields = store.metadata.config_fields
        self.workspaces = store.nodes_of("Workspace")

    def check(self, config: Sequence[float] | np.ndarray) -> tuple[str, str] | None:
        values = np.asarray(config, dtype=float)
        if values.shape != (len(self.fields),) or not np.all(np.isfinite(values)):
            return ("workspace", f"a configuration has {len(self.fields)} finite values "
                    f"({', '.join(self.fields)}), got shape {values.shape}")
        if self.kind == "grid_layout":
            return self._check_grid(values)
        return self._check_box(values)

    def _check_box(self, values: np.ndarray) -> tuple[str, str] | None:
        named = dict(zip(self.fields, values))
        return (self._check_ranges(named) or self._check_reach(named)
                or self._check_containment(named) or self._check_clearance(named))

    def _check_containment(self, named: dict[str, float]) -> tuple[str, str] | None:
        """Containment nodes: every vertex of a body made of ``polygons`` (its own frame),
        posed at ``body_fields`` (x, y, angle), inside ``region`` ([[x_lo, x_hi], [y_lo, y_hi]])."""
        for node in self.store.nodes_of("Containment"):
            props = node.properties
            bx, by, angle = (named[f] for f in props["body_fields"])
            c, s = np.cos(angle), np.sin(angle)
            vertices = np.concatenate([np.asarray(poly, float) for poly in props["polygons"]])
            world = vertices @ np.array([[c, s], [-s, c]]) + np.array([bx, by])
            (x_lo, x_hi), (y_lo, y_hi) = props["region"]
            outside = np.maximum.reduce([x_lo - world[:, 0], world[:, 0] - x_hi,
                                         y_lo - world[:, 1], world[:, 1] - y_hi])
            if outside.max() > 0:
                return ("workspace", f"the body at ({', '.join(props['body_fields'])}) = "
                        f"({bx:.4g}, {by:.4g}, {angle:.3g}) reaches {outside.max():.1f} outside "
                        f"[{x_lo:g}, {x_hi:g}] x [{y_lo:g}, {y_hi:g}] ({node.label})")
        return None

    def _check_clearance(self, named: dict[str, float]) -> tuple[str, str] | None:
        """Clearance nodes: a point (``point_fields``) at least ``min_distance`` from a body
        made of ``polygons`` (its own frame) posed at ``body_fields`` (x, y, angle)."""
        for node in self.store.nodes_of("Clearance"):
            props = node.properties
            bx, by, angle = (named[f] for f in props["body_fields"])
            px, py = (named[f] for f in props["point_fields"])
            c, s = np.cos(angle), np.sin(angle)
            dx, dy = px - bx, py - by
            local = np.array([c * dx + s * dy, -s * dx + c * dy])  # the point in the body's frame
            gap = min(polygon_distance(local, np.asarray(poly, float)) for poly in props["polygons"])
            if gap < float(props["min_distance"]):
                return ("clearance", f"({', '.join(props['point_fields'])}) = ({px:.4g}, {py:.4g}) "
                        f"is {max(gap, 0.0):.1f} from the body's outline, less than "
                        f"{float(props['min_distance']):.1f} ({node.label})")
        return None

    def _check_reach(self, named: dict[str, float]) -> tuple[str, str] | None:
        """Robot nodes with ``base_xy``, ``reach_m`` and ``reach_fields`` (the x, y config
        fields of the object the arm must reach): planar distance from the base <= reach."""
        for robot in self.store.nodes_of("Robot"):
            props = robot.properties
            if not {"base_xy", "reach_m", "reach_fields"} <= set(props):
                continue
            fx, fy = props["reach_fields"]
            distance = float(np.hypot(named[fx] - props["base_xy"][0], named[fy] - props["base_xy"][1]))
            if distance > float(props["reach_m"]):
                return ("reachability", f"({fx}, {fy}) = ({named[fx]:.3f}, {named[fy]:.3f}) is "
                        f"{distance:.3f} m from the {robot.label} base, beyond its "
                        f"{float(props['reach_m']):.2f} m reach")
        return None

    def _check_ranges(self, named: dict[str, float]) -> tuple[str, str] | None:
        for ws in self.workspaces:
            for key, bound in ws.properties.items():
                if key not in named or not isinstance(bound, list) or len(bound) != 2:
                    continue
                lo, hi = float(bound[0]), float(bound[1])
                if not lo <= named[key] <= hi:
                    return ("workspace", f"{key}={named[key]:.4g} is outside [{lo:.4g}, {hi:.4g}] "
                            f"({ws.label})")
        return None

    def _check_grid(self, values: np.ndarray) -> tuple[str, str] | None:
        props = self.workspaces[0].properties
        rows, cols = int(props["rows"]), int(props["cols"])
        n_obstacles = int(props["n_obstacles"])
        min_sep = int(props["min_start_goal_manhattan"])
        if len(values) != 4 + 2 * n_obstacles:
            return ("workspace", f"a layout is start(2), goal(2), {n_obstacles} obstacles(2 each)")
        if not np.all(values == np.round(values)):
            return ("workspace", "grid coordinates must be whole cells")
        cells = [(int(values[i]), int(values[i + 1])) for i in range(0, len(values), 2)]
        names = ["start", "goal"] + [f"obstacle {j + 1}" for j in range(n_obstacles)]
        for name, (r, c) in zip(names, cells):
            if not (0 <= r < rows and 0 <= c < cols):
                return ("workspace", f"{name} ({r},{c}) is outside the {rows}x{cols} grid")
        if len(set(cells)) != len(cells):
            dup = sorted({cell for cell in cells if cells.count(cell) > 1})
            return ("reachability", f"start, goal and obstacles must be distinct cells; {dup} repeat")
        start, goal = cells[0], cells[1]
        separation = abs(start[0] - goal[0]) + abs(start[1] - goal[1])
        if separation < min_sep:
            return ("reachability", f"start {start} and goal {goal} are {separation} apart; "
                    f"the minimum Manhattan separation is {min_sep}")
        if bfs_path(rows, cols, set(cells[2:]), start, goal) is None:
            return ("valid_path", f"no obstacle-free path from start {start} to goal {goal} "
                    f"around obstacles {cells[2:]}")
        return None
