import numpy as np
import pytest

from diseil_ros.constraints import load_store
from diseil_ros.paths import config_dir


@pytest.fixture(scope="session")
def grid_store():
    return load_store(config_dir() / "constraints" / "gridworld.json")


@pytest.fixture(scope="session")
def gridworld():
    from diseil_ros.tasks import make_task

    return make_task("gridworld")


@pytest.fixture
def rng():
    return np.random.default_rng(0)
