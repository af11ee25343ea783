"""Image observations of the robot tasks: a short smoke episode with one 84x84 camera."""
import numpy as np
import pytest

from diseil_ros.tasks import make_task


@pytest.mark.parametrize("name", ["door", "wipe"])
def test_image_smoke_episode(name):
    task = make_task(name, cameras=True)
    state = task.reset(task.heldout_configs()[:1])
    for _ in range(3):
        images = task.observe(state, "image")
        state = task.step(state, np.zeros((1, task.action_dim)))
    assert images.shape == (1, 3, 84, 84) and images.dtype == np.uint8 and images.std() > 5
    assert task.render_frames(task.anchor(state)).shape == (1, 256, 256, 3)
