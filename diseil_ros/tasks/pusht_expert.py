"""The Push-T expert: a push planner that reads the pymunk state.

The paper's expert is a PPO policy; training one does not fit this machine, so this one
plans over the simulator instead, closed loop and memoryless (its action is a function of
the state alone, so it takes over from any anchored state and labels any single state):

1. *Choose a push.* Candidate contacts are points every 10 px along the T's outline, with
   the pusher's pre-contact point just outside the outline; each is tried in three
   directions (into the block along the inward normal, and 0.4 rad either side). Every
   candidate is simulated for ``PUSH_STEPS`` control steps in a private pymunk space, and
   scored by how much it lowers the mean distance of the T's eight outline vertices to
   their goal positions, plus ``TRAVEL_COST`` per pixel the pusher must travel to its
   pre-contact point (so a push under way is kept rather than abandoned for a marginally
   better one across the block). Pre-contact points outside the arena are not tried.
2. *Get there.* A pusher at its pre-contact point pushes; otherwise it follows the shortest
   path around the block (a visibility graph over the vertices of the T inflated by the
   pusher's radius), at most ``TRAVEL_STEP`` px a step. A pusher pressed into the block
   backs off first.

Its limit, as measured (``diseil expert-eval --task pusht``): a block near a wall or corner
of the arena leaves no pre-contact point behind it, and the planner stalls; the store's
workspace keeps the block away from the walls for that reason.
"""
from __future__ import annotations

import numpy as np

PUSHER_RADIUS = 15.0
PUSH_STEPS = 3  # control steps each candidate push is simulated for
PUSH_SPEED = 20.0  # px per control step the pusher's target runs ahead while pushing, at most
FINE_SPEED = 6.0  # ... and at least, near the goal
SPEED_PER_ERROR = 0.5  # push speed (px per step) per px of keypoint error
SIDE_ANGLE = 0.4  # rad either side of the inward normal
TRAVEL_COST = 0.02  # keypoint-error px per px of pusher travel
TRAVEL_STEP = 40.0  # px per step at most while travelling
AT_CONTACT = 6.0  # px from the pre-contact point at which the pusher pushes
ARENA = (22.0, 490.0)  # where the pusher's centre can be (walls at 5 and 506, 2 px thick)
ROUTE_CANDIDATES = 5  # best-scored pushes whose travel is routed around the block

# The T's outline in the block's frame (gym-pusht's add_tee, scale 30): the bar's top
# edge is the body origin's line; the stem hangs below it.
OUTLINE = np.array([(-60, 0), (60, 0), (60, 30), (15, 30), (15, 120), (-15, 120), (-15, 30),
                    (-60, 30)], float)
CENTRE_OF_GRAVITY = np.array([0.0, 45.0])


def to_world(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Block-frame points (n, 2) in the world, for a block pose (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.asarray(points, float) @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2], float)


class PushPlanner:
    """``act(state)`` for one simulator state (the task's 10-vector: pusher x, y, vx, vy,
    block x, y, angle, vx, vy, angular velocity) -> the pusher's target position (px)."""

    def __init__(self, goal_pose: np.ndarray, make_space) -> None:
        import shapely.geometry as sg

        self._sg = sg
        self.goal_pose = np.asarray(goal_pose, float)
        self.goal_points = to_world(self.goal_pose, OUTLINE)
        self._make_space = make_space  # () -> (space, pusher body, block body, physics step)
        self._cache: dict[bytes, list[tuple[float, np.ndarray, np.ndarray]]] = {}
        self.contacts, self.normals = self._contact_points()

    def _contact_points(self) -> tuple[np.ndarray, np.ndarray]:
        sg = self._sg
        polygon = sg.Polygon(OUTLINE)
        points, normals = [], []
        for i in range(len(OUTLINE)):
            a, b = OUTLINE[i], OUTLINE[(i + 1) % len(OUTLINE)]
            edge = b - a
            length = float(np.linalg.norm(edge))
            u = edge / length
            n = np.array([u[1], -u[0]])
            if polygon.contains(sg.Point(*(a + edge / 2 + n * 2))):
                n = -n  # outward
            for f in np.arange(8.0, length - 7.0, 10.0):
                p = a + u * f
                pre = p + n * (PUSHER_RADIUS + 3)
                # near a concave corner the pre-contact point would sit in the other edge
                if polygon.distance(sg.Point(*pre)) > PUSHER_RADIUS + 2:
                    points.append(p)
                    normals.append(n)
        return np.array(points), np.array(normals)

    def keypoint_error(self, pose: np.ndarray) -> float:
        """Mean distance (px) of the T's outline vertices from their goal positions."""
        return float(np.linalg.norm(to_world(pose, OUTLINE) - self.goal_points, axis=1).mean())

    def push_speed(self, pose: np.ndarray) -> float:
        """Long pushes far from the goal, short ones for the final alignment."""
        return float(np.clip(SPEED_PER_ERROR * self.keypoint_error(pose), FINE_SPEED, PUSH_SPEED))

    def _pushes(self, pose: np.ndarray) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """(keypoint error after the push, pre-contact point, push direction) per candidate."""
        key = np.round(pose, 4).tobytes()
        if key in self._cache:
            return self._cache[key]
        space, pusher, block, physics = self._make_space()
        contacts = to_world(pose, self.contacts)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        normals = self.normals @ np.array([[c, s], [-s, c]])
        out = []
        speed = self.push_speed(pose)
        for p, n in zip(contacts, normals):
            pre = p + n * (PUSHER_RADIUS + 3)
            if not (ARENA[0] <= pre[0] <= ARENA[1] and ARENA[0] <= pre[1] <= ARENA[1]):
                continue
            for angle in (0.0, SIDE_ANGLE, -SIDE_ANGLE):
                ca, sa = np.cos(angle), np.sin(angle)
                d = np.array([-(ca * n[0] - sa * n[1]), -(sa * n[0] + ca * n[1])])
                pusher.position, pusher.velocity = tuple(pre), (0.0, 0.0)
                block.angle = float(pose[2])  # the angle first: it turns about the centre of gravity
                block.position, block.velocity = (float(pose[0]), float(pose[1])), (0.0, 0.0)
                block.angular_velocity = 0.0
                for k in range(PUSH_STEPS):
                    physics(pre + d * speed * (k + 1))
                after = np.array([block.position[0], block.position[1], block.angle])
                out.append((self.keypoint_error(after), pre, d))
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = out
        return out

    def _route(self, pose: np.ndarray, start: np.ndarray, goal: np.ndarray
               ) -> tuple[np.ndarray | None, float]:
        """The first waypoint and the length of the shortest path from start to goal that
        keeps the pusher off the block (None, inf when there is none)."""
        sg = self._sg
        tee = sg.Polygon(to_world(pose, OUTLINE))
        obstacle = tee.buffer(PUSHER_RADIUS - 2, join_style=2)
        ring = np.array(tee.buffer(PUSHER_RADIUS + 12, join_style=2).exterior.coords)[:-1]
        ring = ring[(ring >= ARENA[0]).all(1) & (ring <= ARENA[1]).all(1)]
        nodes = [np.asarray(start, float), *ring, np.asarray(goal, float)]
        n = len(nodes)
        dist = np.full(n, np.inf)
        dist[0] = 0.0
        prev = [-1] * n
        done = np.zeros(n, bool)
        for _ in range(n):
            u = int(np.argmin(np.where(done, np.inf, dist)))
            if not np.isfinite(dist[u]) or u == n - 1:
                break
            done[u] = True
            for v in range(n):
                if done[v]:
                    continue
                w = float(np.linalg.norm(nodes[u] - nodes[v]))
                if dist[u] + w < dist[v] and not obstacle.intersects(
                        sg.LineString([nodes[u], nodes[v]])):
                    dist[v] = dist[u] + w
                    prev[v] = u
        if not np.isfinite(dist[-1]):
            return None, float("inf")
        v = n - 1
        while prev[v] != 0:
            v = prev[v]
        return nodes[v], float(dist[-1])

    def act(self, state: np.ndarray) -> np.ndarray:
        sg = self._sg
        s = np.asarray(state, float)
        pusher, pose = s[:2], s[4:7]
        tee = sg.Polygon(to_world(pose, OUTLINE))
        here = sg.Point(*pusher)
        if tee.distance(here) < PUSHER_RADIUS - 1.5:  # pressed into the block: back off
            nearest = np.array(tee.exterior.interpolate(tee.exterior.project(here)).coords[0])
            away = pusher - nearest
            return pusher + away / max(float(np.linalg.norm(away)), 1e-6) * 10.0
        base = self.keypoint_error(pose)
        scored = sorted(((error - base + TRAVEL_COST * float(np.linalg.norm(pusher - pre)), i, pre, d)
                         for i, (error, pre, d) in enumerate(self._pushes(pose))),
                        key=lambda row: (row[0], row[1]))
        best: tuple[float, np.ndarray] | None = None
        for k, (score, _, pre, d) in enumerate(scored):
            if np.linalg.norm(pusher - pre) < AT_CONTACT:
                return pre + d * self.push_speed(pose)
            waypoint, length = self._route(pose, pusher, pre)
            if waypoint is not None:
                total = score + TRAVEL_COST * (length - float(np.linalg.norm(pusher - pre)))
                if best is None or total < best[0]:
                    best = (total, waypoint)
            if k + 1 >= ROUTE_CANDIDATES and best is not None:
                break
        if best is None:
            return pusher.copy()  # nowhere to push from: hold still
        delta = best[1] - pusher
        return pusher + delta * min(1.0, TRAVEL_STEP / max(float(np.linalg.norm(delta)), 1e-6))
