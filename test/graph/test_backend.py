"""The graph backend's waits: a fit or a rollout gets what its size needs, not the plain
service timeout (a default Push-T image fit outlasts 120 s on this CPU)."""
from types import SimpleNamespace

import numpy as np

from diseil_ros.config import load_config
from diseil_ros.graph.backend import LEARNERS_PER_FIT, SECONDS_PER_TRAIN_STEP, GraphBackend
from diseil_ros.nodes.services import SECONDS_PER_EPISODE_STEP
from diseil_ros.srv import Demonstrate, Rollout
from diseil_ros.tasks import make_task


def backend(task: str):
    return SimpleNamespace(cfg=load_config(task=task), task=make_task(task), timeout=120.0)


def test_a_fit_waits_for_its_train_steps():
    pusht = backend("pusht")
    steps = pusht.cfg.diffusion.train_steps  # 5000 in config/pusht.yaml
    assert GraphBackend.deadline(pusht, "fit") == SECONDS_PER_TRAIN_STEP * LEARNERS_PER_FIT * steps
    grid = backend("gridworld")
    assert GraphBackend.deadline(grid, "fit") == max(
        120.0, SECONDS_PER_TRAIN_STEP * LEARNERS_PER_FIT * grid.cfg.policy.max_train_steps)


def test_a_rollout_waits_for_its_episodes_and_steps():
    pusht = backend("pusht")
    configs = pusht.task.heldout_configs()
    held_out = Rollout.Request(config_length=5, configs=configs.ravel().tolist(), max_steps=0,
                               controller=Rollout.Request.POLICY)
    assert GraphBackend.deadline(pusht, "rollout", held_out) == SECONDS_PER_EPISODE_STEP * 100 * 300
    expert = Rollout.Request(config_length=5, configs=configs[:1].ravel().tolist(),
                             controller=Rollout.Request.EXPERT)  # an expert may run 4 horizons
    assert GraphBackend.deadline(pusht, "rollout", expert) == SECONDS_PER_EPISODE_STEP * 1200
    one_step = Rollout.Request(anchor_length=16, anchors=np.zeros(16).tolist(), max_steps=1)
    assert GraphBackend.deadline(pusht, "rollout", one_step) == 120.0  # the timeout, at least
    assert GraphBackend.deadline(pusht, "loss") == 120.0


def test_an_expert_demonstration_waits_for_the_relays_rollout_and_more():
    """The relay waits for its expert rollout by its steps (a Push-T D0 demonstration beside a
    busy machine outlasted the relay's plain 60 s), and the coordinator a timeout past that."""
    pusht = backend("pusht")
    demo = Demonstrate.Request()
    assert GraphBackend.deadline(pusht, "demonstrate", demo) == 120.0 + SECONDS_PER_EPISODE_STEP * 1200
    labels = Demonstrate.Request(state_length=16, label_states=np.zeros(32).tolist())
    assert GraphBackend.deadline(pusht, "demonstrate", labels) == 120.0  # one step: the timeout
