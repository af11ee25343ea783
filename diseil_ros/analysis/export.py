"""``diseil export RUN --format robomimic --out DIR``: a finished run's demonstrations (D0,
then the one each round asked for) as a dataset another trainer reads.

robomimic's HDF5 layout (robomimic.github.io, "Datasets: Overview"): ``data`` holds
``total`` and ``env_args``, and one ``demo_N`` group per demonstration with
``num_samples``, ``actions`` (T, A), ``rewards`` and ``dones`` (T,), the task's privileged
``states`` (T, P) and ``obs/<key>``; ``mask/<filter key>`` lists demonstrations by name.
Observations are the run's own (``obs/state`` float32, or ``obs/camera_image`` rgb8
frames as recorded) and, for a state run, the task's pictures of the recorded states
(``obs/camera_image``, ``Task.render_frames``). Rewards are sparse: 1 at the last step of
a demonstration that reached the goal. GridWorld's discrete actions are (T, 1) integers.

``env_args`` names the diseil_ros task; it is not a robosuite or gym registration, so
robomimic trains on the data but rolls a policy out only through diseil_ros.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable

import numpy as np

from diseil_ros.recording.decode import image_hwc, rows, unpack_actions, unpack_observations
from diseil_ros.recording.resume import RecordedRun, read_run

FORMATS = ("robomimic",)
Render = Callable[[np.ndarray], np.ndarray]  # (T, P) states -> (T, H, W, 3) uint8 pictures
STATE_KEY, IMAGE_KEY = "state", "camera_image"


@dataclass
class ExportedDemo:
    """One demonstration of D as the dataset holds it."""

    round_index: int  # 0: D0
    kind: str  # "D0", or the prescription kind of the round that asked for it
    taught_by: str
    success: bool
    start_config: np.ndarray
    obs: dict[str, np.ndarray]  # key -> (T, ...) per step
    actions: np.ndarray  # (T, A), or (T, 1) integers for a discrete task
    states: np.ndarray  # (T, P) the task's privileged state before each step

    @property
    def length(self) -> int:
        return len(self.actions)


def finished_run(run_dir: Path) -> RecordedRun:
    """The run in ``run_dir``, refused in one line unless it finished."""
    try:
        run = read_run(run_dir)
    except FileNotFoundError:
        raise ValueError(f"{run_dir}: no round bags here; export a run folder") from None
    if not run.finished:
        raise ValueError(f"{run_dir}: the run has not finished ({len(run.rounds)} rounds "
                         f"recorded); finish it with diseil run --resume {run_dir}, then export")
    return run


def demonstrations(run: RecordedRun, render: Render | None = None) -> list[ExportedDemo]:
    """D in the order it grew. ``render`` ((T, P) states -> (T, H, W, 3) uint8) draws a
    state run's frames; None leaves them out."""
    kinds = {r.round: str(r.prescription_kind) for r in run.rounds}
    out = []
    for msg in run.decoded_demos:
        states = rows(msg.privileged, msg.privileged_dim)
        actions = unpack_actions(msg.actions, msg.action_dim)
        if msg.images:
            obs = {IMAGE_KEY: np.stack([image_hwc(m) for m in msg.images])}
        else:
            obs = {STATE_KEY: unpack_observations(msg)}
            if render is not None and len(states):
                obs[IMAGE_KEY] = np.asarray(render(states), np.uint8)
        if any(len(v) != len(actions) for v in obs.values()) or (
                len(states) and len(states) != len(actions)):
            raise ValueError(f"round {msg.round_index}: a demonstration's observations, states "
                             f"and {len(actions)} actions differ in length")
        out.append(ExportedDemo(
            round_index=int(msg.round_index), kind=kinds.get(int(msg.round_index), "D0"),
            taught_by=msg.taught_by or "scripted", success=bool(msg.success),
            start_config=np.asarray(msg.start.config, float), obs=obs,
            actions=actions[:, None] if actions.ndim == 1 else actions, states=states))
    return out


def write_robomimic(run: RecordedRun, demos: list[ExportedDemo], path: Path) -> Path:
    import h5py

    start = run.start
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["total"] = sum(d.length for d in demos)
        data.attrs["env_args"] = json.dumps({
            "env_name": f"diseil_ros/{start.task}", "env_type": None,
            "env_kwargs": {"task": start.task, "obs": start.obs}})
        data.attrs["diseil_ros"] = json.dumps({
            "run_id": start.run_id, "method": start.method, "seed": start.seed,
            "budget": start.budget, "budget_unit": start.budget_unit, "d0_size": start.d0_size,
            "policy": start.fairness.policy, "expert": start.fairness.expert})
        for i, d in enumerate(demos):
            g = data.create_group(f"demo_{i}")
            g.attrs["num_samples"] = d.length
            g.attrs.update({"round": d.round_index, "prescription_kind": d.kind,
                            "taught_by": d.taught_by, "success": d.success,
                            "start_config": d.start_config})
            g.create_dataset("actions", data=d.actions)
            g.create_dataset("states", data=d.states)
            dones = np.zeros(d.length, np.int64)
            dones[-1] = 1
            g.create_dataset("dones", data=dones)
            g.create_dataset("rewards", data=dones * float(d.success))
            for key, values in d.obs.items():
                g.create_dataset(f"obs/{key}", data=values,
                                 compression="gzip" if values.dtype == np.uint8 else None)
        names = np.array([f"demo_{i}" for i in range(len(demos))], dtype="S")
        f.create_dataset("mask/d0", data=names[[d.round_index == 0 for d in demos]])
        f.create_dataset("mask/acquired", data=names[[d.round_index > 0 for d in demos]])
    return path


def export_run(run_dir: Path, fmt: str, out: Path, images: bool = True) -> Path:
    """Write ``run_dir``'s demonstrations to ``out`` (a folder, created if its parent
    exists) in ``fmt``; the file written."""
    if fmt not in FORMATS:
        raise ValueError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    run = finished_run(Path(run_dir))
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: its parent folder does not exist")
    out.mkdir(exist_ok=True)
    target = out / f"{run.start.run_id}.hdf5"
    if target.exists():
        raise ValueError(f"{target} exists; export into another folder or remove it")
    render: Render | None = None
    if images and run.start.obs == "state":
        from diseil_ros.tasks import make_task

        render = make_task(run.start.task, cameras=True).render_frames
    return write_robomimic(run, demonstrations(run, render), target)
