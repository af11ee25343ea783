"""``diseil export``: a finished run's demonstrations as a robomimic dataset, read back in
robomimic's layout and with robomimic's own SequenceDataset, against the run's bags."""
import json
import shutil

import h5py
import numpy as np
import pytest

from diseil_ros.cli import main
from diseil_ros.config import load_config
from diseil_ros.recording.decode import rows, unpack_actions
from diseil_ros.recording.resume import read_run
from diseil_ros.run.in_process import run_in_process_recorded

TINY_LIFT = {"budget": 1, "d0_size": 2, "rollouts_per_round": 2, "heldout_limit": 2,
             "diffusion": {"train_steps": 30, "hidden": 64}}


@pytest.fixture(scope="module")
def gridworld_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run"
    run_in_process_recorded(load_config(overrides={"budget": 3, "seed": 0}), out, progress=False)
    return out


def export(run_dir, out, *extra):
    assert main(["export", str(run_dir), "--out", str(out), *extra]) == 0
    (path,) = out.glob("*.hdf5")
    return path


def check_against_the_bags(path, run_dir, image_shape):
    """Every demonstration of D, in order: its frames, actions, states and boundary."""
    run = read_run(run_dir)
    kinds = ["D0"] * run.start.d0_size + [str(r.prescription_kind) for r in run.rounds]
    with h5py.File(path, "r") as f:
        data = f["data"]
        assert len(data) == len(run.decoded_demos) == run.start.d0_size + len(run.rounds)
        assert data.attrs["total"] == sum(m.length for m in run.decoded_demos)
        assert json.loads(data.attrs["env_args"])["env_name"] == f"diseil_ros/{run.start.task}"
        for i, (msg, kind) in enumerate(zip(run.decoded_demos, kinds)):
            demo = data[f"demo_{i}"]
            assert demo.attrs["num_samples"] == msg.length == len(demo["actions"])
            assert demo.attrs["prescription_kind"] == kind
            assert demo.attrs["round"] == msg.round_index
            actions = unpack_actions(msg.actions, msg.action_dim)
            np.testing.assert_array_equal(demo["actions"][:].reshape(actions.shape), actions)
            np.testing.assert_array_equal(demo["states"][:], rows(msg.privileged,
                                                                  msg.privileged_dim))
            assert demo["dones"][:].tolist() == [0] * (msg.length - 1) + [1]
            assert demo["rewards"][-1] == float(msg.success)
            frames = demo["obs/camera_image"]
            assert frames.shape[0] == msg.length and frames.shape[-1] == 3
            assert image_shape is None or frames.shape[1:] == image_shape
            assert demo["obs/camera_image"].dtype == np.uint8
        names = [n.decode() for n in f["mask/acquired"][:]]
        assert names == [f"demo_{i}" for i in range(run.start.d0_size, len(kinds))]
    return run


def test_a_gridworld_run_exports_every_demonstration_as_the_bags_hold_it(gridworld_run, tmp_path):
    path = export(gridworld_run, tmp_path / "dataset")
    run = check_against_the_bags(path, gridworld_run, (80, 80, 3))
    with h5py.File(path, "r") as f:
        state = f["data/demo_0/obs/state"]
        assert state.dtype == np.float32 and state.shape[0] == run.decoded_demos[0].length


def test_robomimic_reads_the_export_with_its_own_dataset_class(gridworld_run, tmp_path):
    import robomimic.utils.dataset as dataset
    import robomimic.utils.obs_utils as obs_utils

    path = export(gridworld_run, tmp_path / "dataset")
    obs_utils.initialize_obs_utils_with_obs_specs(
        {"obs": {"low_dim": ["state"], "rgb": ["camera_image"]}})
    data = dataset.SequenceDataset(
        hdf5_path=str(path), obs_keys=("state", "camera_image"),
        dataset_keys=("actions", "rewards", "dones"), load_next_obs=False, frame_stack=1,
        seq_length=1, pad_frame_stack=True, pad_seq_length=True, get_pad_mask=False,
        goal_mode=None, hdf5_cache_mode=None, hdf5_use_swmr=True, hdf5_normalize_obs=False,
        filter_by_attribute="acquired")
    run = read_run(gridworld_run)
    assert data.n_demos == len(run.rounds) == 3
    assert len(data) == sum(m.length for m in run.decoded_demos[run.start.d0_size:])
    first = data[0]
    assert first["obs"]["camera_image"].shape == (1, 80, 80, 3)
    assert first["actions"].shape == (1, 1)


def test_a_run_that_did_not_finish_is_refused_in_one_line(gridworld_run, tmp_path, capsys):
    partial = tmp_path / "partial"
    shutil.copytree(gridworld_run, partial)
    shutil.rmtree(partial / "round_003")
    assert main(["export", str(partial), "--out", str(tmp_path / "dataset")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "has not finished" in err and "--resume" in err
    assert not (tmp_path / "dataset").exists()


def test_an_export_never_overwrites_and_needs_an_existing_parent(gridworld_run, tmp_path, capsys):
    export(gridworld_run, tmp_path / "dataset")
    assert main(["export", str(gridworld_run), "--out", str(tmp_path / "dataset")]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["export", str(gridworld_run), "--out", str(tmp_path / "no" / "such")]) == 2
    assert "parent folder does not exist" in capsys.readouterr().err


def test_a_lift_run_exports_its_arm_actions_and_the_pictures_of_its_states(tmp_path):
    run_dir = tmp_path / "lift"
    run_in_process_recorded(load_config(task="lift", overrides=TINY_LIFT), run_dir,
                            progress=False)
    path = export(run_dir, tmp_path / "dataset")
    run = check_against_the_bags(path, run_dir, None)
    with h5py.File(path, "r") as f:
        actions = f["data/demo_0/actions"]
        assert actions.ndim == 2 and actions.shape[1] == run.decoded_demos[0].action_dim > 1
        frames = f["data/demo_0/obs/camera_image"]
        assert frames.ndim == 4 and frames.shape[-1] == 3 and frames[:].std() > 0
