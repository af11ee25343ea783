"""Wipe (robosuite) on a UR5e with the wiping pad: wipe every dirt marker off the table
(Appendix B).

Configuration xi = (start_x, start_y, heading, curvature): the marker layout. robosuite's
arena draws a path of 100 markers 5 mm apart from a uniform start inside the table's
coverage area (x in [0.02, 0.28], y in [-0.22, 0.22] in the world here) with random turns;
a prescription needs the layout to follow from a few numbers, so the random turns are
replaced by a constant curvature (rad per marker, |c| <= 0.03, i.e. up to 3 rad over the
path) and a heading that mirrors at the coverage bounds, which keeps every marker on the
table as the arena's resampling does. The layout and the wiped set live outside
``mjData`` (marker bodies are model-side), so both travel with each episode's simulator
state (``_scene_state``). Horizon 200 control steps at 20 Hz (the expert needs about 75).

State observation (20): end-effector position (3) and quaternion (4), the nearest
remaining marker (2) and the next 4 remaining markers along the path (8) relative to the
end-effector, the remaining-dirt centroid relative to it (2), the proportion wiped (1).
Descriptor phi (Table tab:descriptor): remaining-dirt centroid (2), proportion wiped,
end-effector-to-centroid distance, markers remaining, progress.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from diseil_ros.tasks.geometry import mat_to_quat, rotvec
from diseil_ros.tasks.robot import RobosuiteTask

N_MARKERS = 100
MARKER_STEP = 0.005  # m between consecutive markers (robosuite's WipeArena)
TABLE_XY = (0.15, 0.0)  # the table's centre in the world
COVERAGE = (0.13, 0.22)  # half extents markers stay within (0.6 coverage, less half a line)
SURFACE_Z = 0.9
PRESS_DEPTH = 0.02  # the pad's target below the surface: wiping needs it pressed in
TRAVEL_Z = SURFACE_Z + 0.05
WIPE_SPEED = 0.02  # m per step while wiping
LOOKAHEAD = 4


@lru_cache(maxsize=4096)
def marker_layout(start_x: float, start_y: float, heading: float, curvature: float) -> np.ndarray:
    """(N_MARKERS, 2) world x, y of the markers of one layout, in path order."""
    cx, cy = TABLE_XY
    bx, by = COVERAGE
    pos = np.array([start_x, start_y], float)
    out = np.empty((N_MARKERS, 2))
    for i in range(N_MARKERS):
        out[i] = pos
        heading += curvature
        nxt = pos + MARKER_STEP * np.array([np.cos(heading), np.sin(heading)])
        if abs(nxt[0] - cx) > bx:
            heading = np.pi - heading
        if abs(nxt[1] - cy) > by:
            heading = -heading
        pos = pos + MARKER_STEP * np.array([np.cos(heading), np.sin(heading)])
        pos = np.clip(pos, [cx - bx, cy - by], [cx + bx, cy + by])
    out.flags.writeable = False
    return out


def _centroid(remaining: np.ndarray, eef: np.ndarray) -> np.ndarray:
    """The remaining dirt's centroid (x, y); the pad's own position once all is wiped."""
    return remaining.mean(axis=0) if len(remaining) else eef[:2]


class Wipe(RobosuiteTask):
    name = "wipe"
    env_name = "Wipe"

    def native_ranges(self) -> dict[str, tuple[float, float]]:
        cx, cy = TABLE_XY
        bx, by = COVERAGE
        return {"start_x": (cx - bx, cx + bx), "start_y": (cy - by, cy + by),
                "heading": (-np.pi, np.pi), "curvature": (-0.03, 0.03)}

    # scene ---------------------------------------------------------------------------
    def _bind(self) -> None:
        env = self.env
        model = env.sim.model
        self._markers = list(env.model.mujoco_arena.markers)
        if len(self._markers) != N_MARKERS:
            raise RuntimeError(f"Wipe has {len(self._markers)} markers, expected {N_MARKERS}")
        self._marker_bodies = [model.body_name2id(m.root_body) for m in self._markers]
        self._marker_geoms = [model.geom_name2id(m.visual_geoms[0]) for m in self._markers]
        self._table_body = model.body_name2id("table")
        _, mat = self._eef()
        flat = np.array([mat[0, 0], mat[1, 0], 0.0])
        flat /= np.linalg.norm(flat)
        down = np.array([0.0, 0.0, -1.0])
        self._pad_down = np.stack([flat, np.cross(down, flat), down], axis=1)
        self._layout = np.array([TABLE_XY[0], TABLE_XY[1], 0.0, 0.0])
        self._set_scene_state(np.r_[self._layout, np.zeros(N_MARKERS)])

    def _scene_state(self) -> np.ndarray:
        wiped = {id(m) for m in self.env.wiped_markers}
        return np.r_[self._layout, [float(id(m) in wiped) for m in self._markers]]

    def _set_scene_state(self, values: np.ndarray) -> None:
        layout, wiped = np.asarray(values[:4], float), np.asarray(values[4:]) > 0.5
        self._layout = layout
        model = self.env.sim.model
        table = model.body_pos[self._table_body]
        xy = marker_layout(*(float(v) for v in layout))
        for i, (body, geom) in enumerate(zip(self._marker_bodies, self._marker_geoms)):
            model.body_pos[body] = [xy[i, 0] - table[0], xy[i, 1] - table[1], SURFACE_Z - table[2]]
            model.geom_rgba[geom][3] = 0.0 if wiped[i] else 1.0
        self.env.wiped_markers = [m for m, w in zip(self._markers, wiped) if w]

    def _place(self, config: np.ndarray) -> None:
        self._set_scene_state(np.r_[config, np.zeros(N_MARKERS)])

    def _remaining(self) -> np.ndarray:
        """(R, 2) x, y of the markers not yet wiped, in path order."""
        wiped = self._scene_state()[4:] > 0.5
        return marker_layout(*(float(v) for v in self._layout))[~wiped]

    def _success(self) -> bool:
        return len(self.env.wiped_markers) == N_MARKERS

    def _state_obs(self) -> np.ndarray:
        eef, mat = self._eef()
        remaining = self._remaining()
        if len(remaining):
            nearest = int(np.argmin(np.linalg.norm(remaining - eef[:2], axis=1)))
            ahead = remaining[nearest:nearest + 1 + LOOKAHEAD]
            ahead = np.concatenate([ahead, np.repeat(ahead[-1:], 1 + LOOKAHEAD - len(ahead), 0)])
        else:
            ahead = np.repeat(eef[None, :2], 1 + LOOKAHEAD, 0)
        centroid = _centroid(remaining, eef)
        return np.concatenate([eef, mat_to_quat(mat), (ahead - eef[:2]).ravel(), centroid - eef[:2],
                               [1.0 - len(remaining) / N_MARKERS]]).astype(np.float32)

    # descriptor, text ------------------------------------------------------------------
    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray:
        self._load(np.asarray(anchor, float)[1 + self.config_length:])
        remaining = self._remaining()
        eef, _ = self._eef()
        centroid = _centroid(remaining, eef)
        return np.array([centroid[0], centroid[1], 1.0 - len(remaining) / N_MARKERS,
                         float(np.linalg.norm(centroid - eef[:2])), float(len(remaining)),
                         t_star / max(1, episode_length)])

    def describe_state(self, anchor: np.ndarray) -> str:
        a = np.asarray(anchor, float)
        self._load(a[1 + self.config_length:])
        remaining = self._remaining()
        eef, _ = self._eef()
        centroid = _centroid(remaining, eef)
        return (f"remaining={len(remaining)}/{N_MARKERS} dirt_centroid=({centroid[0]:.3f},"
                f"{centroid[1]:.3f}) pad=({eef[0]:.3f},{eef[1]:.3f},{eef[2]:.3f}) "
                f"pad_height={eef[2] - SURFACE_Z:.3f} t={int(a[0])}")

    # expert ----------------------------------------------------------------------------
    def _expert(self) -> np.ndarray:
        """Pad flat and pressed in, onto the nearest remaining marker, repeatedly: the
        markers lie on a path, so the nearest one after a wipe is the next along it.
        Far from the dirt and off the table, it travels at TRAVEL_Z first. Closed loop on
        the wiped set, so it takes over from any anchored state."""
        eef, mat = self._eef()
        remaining = self._remaining()
        action = np.zeros(6)
        action[3:6] = np.clip(rotvec(self._pad_down @ mat.T) / 0.5 * 1.5, -1.0, 1.0)
        if not len(remaining):
            return action
        nearest = remaining[int(np.argmin(np.linalg.norm(remaining - eef[:2], axis=1)))]
        horizontal = nearest - eef[:2]
        if np.linalg.norm(horizontal) > 0.05 and eef[2] > SURFACE_Z + 0.03:
            target = np.r_[nearest, TRAVEL_Z]
        else:
            target = np.r_[eef[:2] + np.clip(horizontal, -WIPE_SPEED, WIPE_SPEED),
                           SURFACE_Z - PRESS_DEPTH]
        action[:3] = np.clip((target - eef) / 0.05 * 1.5, -1.0, 1.0)
        return action
