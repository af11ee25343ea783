import os

import numpy as np
import pytest

from diseil_ros.constraints import load_store
from diseil_ros.paths import config_dir


@pytest.fixture(scope="session", autouse=True)
def teacher_key_file(tmp_path_factory):
    """The station's credential in this session's own file (never the user's), which every
    process the tests start inherits."""
    from diseil_ros.nodes.teacher_key import KEY_ENV

    path = tmp_path_factory.mktemp("teacher_key") / "teacher.key"
    before = os.environ.get(KEY_ENV)
    os.environ[KEY_ENV] = str(path)
    yield path
    if before is None:
        os.environ.pop(KEY_ENV, None)
    else:
        os.environ[KEY_ENV] = before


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


@pytest.fixture(scope="session")
def model_server(tmp_path_factory):
    """A real OpenAI-compatible server on 127.0.0.1 (llama-cpp-python, SmolLM2-135M)."""
    from diseil_ros.reasoning.local_server import LocalModelServer

    log = tmp_path_factory.mktemp("model_server") / "server.log"
    server = LocalModelServer(log=log)
    try:
        yield server.start()
    finally:
        server.stop()


@pytest.fixture(scope="session")
def small_model_config(model_server):
    """Reasoning settings that point the stack at the test server (text-only model)."""
    from diseil_ros.reasoning.local_server import MODEL_ALIAS

    return {"base_url": model_server, "server": "llama_cpp", "pm_model": MODEL_ALIAS,
            "vlm_model": MODEL_ALIAS, "use_vlm": False}
