"""Real processes on real DDS, each test on its own ROS domain, traffic kept on loopback."""
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest



def _domain_block() -> range:
    """The ROS domains this pytest process may use. Under ``pytest -n N`` (xdist) each
    worker gets its own slice of 100-232, so two workers never share a domain."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw"):
        size = 133 // int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
        first = 100 + int(worker[2:]) * size
        return range(first, first + size)
    first = 100 + os.getpid() % 60
    return range(first, 233)


def _claimed_domains(block: range) -> Iterator[int]:
    """The domains of ``block`` this process can claim (``nodes.domains``: the lock a
    coordinator that picks its own domain respects), each held until the process exits. A
    bench under test picks free domains while another worker's test graph runs: on an
    unclaimed domain both graphs answered each other's calls."""
    from diseil_ros.nodes.domains import claim

    for domain in block:
        if claim(domain):
            yield domain


DOMAIN_BLOCK = _domain_block()
_DOMAINS = _claimed_domains(DOMAIN_BLOCK)
VENV_BIN = Path(sys.executable).parent
GRAPH_RUN_BUDGET = 20  # the README default


def sigint_default() -> None:
    """A child's ``preexec_fn``: the default SIGINT disposition. A process started with
    SIGINT ignored (a background job of a non-interactive shell, a pytest-xdist worker)
    passes that on, Python then keeps ignoring it, and a Ctrl-C under test never arrives."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def ros_env(domain: int) -> dict[str, str]:
    env = os.environ.copy()
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    return env


@pytest.fixture
def domain() -> int:
    value = next(_DOMAINS, None)
    assert value is not None, f"every domain of this worker's {DOMAIN_BLOCK} is taken"
    return value


def our_node_processes(domain: int) -> list[str]:
    """Node processes still running on this test's domain."""
    left = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(b"diseil_ros.nodes." in part for part in cmd) and \
                f"ROS_DOMAIN_ID={domain}".encode() in env:
            left.append(b" ".join(cmd).decode(errors="replace"))
    return left


def our_shm_files(domain: int) -> list[str]:
    """Fast DDS port files of this domain (7400 + 250 * domain + offsets) left in /dev/shm."""
    base = 7400 + 250 * domain
    names = []
    for p in Path("/dev/shm").glob("*fastrtps_port*"):
        digits = "".join(ch for ch in p.name.split("port", 1)[1] if ch.isdigit())
        if digits and base <= int(digits) < base + 250:
            names.append(p.name)
    return names


def taught_run(task: str, out, domain: int, settings: list[str]) -> subprocess.Popen:
    """A B = 1 run of ``task`` (seed 0) whose expert is the teacher station, started in the
    background with its output piped: the station tests play the person meanwhile."""
    return subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--task", task,
                             "--seed", "0", "--budget", "1", "--out", str(out),
                             "--set", "expert=teacher", *settings],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def person_at_the_page(driver, run: subprocess.Popen, look: str, timeout: float,
                       shots: dict[str, bytes]):
    """Play the person at the station while ``run`` goes on: poll the page (``look`` is the
    script that reads what they look at), accept the first request (its screenshot goes to
    ``shots``), and yield every other view for the test to act on; a person's reaction time
    passes between polls."""
    from selenium.webdriver.common.by import By

    deadline = time.monotonic() + timeout
    accepted = False
    view: dict = {}
    while run.poll() is None:
        if time.monotonic() > deadline:
            run.kill()
            raise AssertionError(f"the taught run did not finish: {run.stdout.read()[-2000:]}"
                                 f"\npage: {view.get('request', {}).get('phase')} step "
                                 f"{(view.get('step') or {}).get('step')}")
        view = driver.execute_script(look)
        if view["request"]["phase"] == "deciding" and not accepted:
            shots["request"] = driver.get_screenshot_as_png()
            driver.find_element(By.ID, "accept").click()
            accepted = True
        else:
            yield view
        time.sleep(0.05)  # a person's reaction time, and the CPU left to render


def run_cli(args: list[str], domain: int, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "diseil_ros.cli", *args], env=ros_env(domain),
                          capture_output=True, text=True, timeout=timeout)


def wait_for(predicate, timeout: float, what: str, detail=None) -> None:
    """Poll ``predicate``; on timeout fail, with ``detail()`` (what is still wrong) if given."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            extra = f": {detail()}" if detail else ""
            raise AssertionError(f"timed out waiting for {what}{extra}")
        time.sleep(0.1)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def station(domain):
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "teach", "--port", str(port)],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "the station exited"
            assert time.monotonic() < deadline, "the station printed no URL"
            if (found := re.search(r"station: (http://127\.0\.0\.1:\d+/\?token=\S+)", line)):
                url = found.group(1)
        while True:  # serving?
            try:
                urllib.request.urlopen(url, timeout=2).read()
                break
            except (urllib.error.URLError, ConnectionError):
                assert time.monotonic() < deadline
                time.sleep(0.1)
        yield url, port
    finally:
        proc.terminate()
        proc.wait(20)


def headless_chromium():
    """Debian's chromium through selenium, headless, with a window a person would use."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    assert chromium and driver, "scripts/setup.sh installs chromium and chromium-driver"
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1000"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(driver), options=options)


@pytest.fixture(scope="session")
def graph_run(tmp_path_factory):
    """The README's default run, through the installed coordinator (what `ros2 run` executes),
    once per session: test_graph and test_report read it."""
    domain = next(_DOMAINS)
    out = tmp_path_factory.mktemp("graph") / "run"
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    assert exe.is_file(), "run scripts/setup.sh: it installs lib/diseil_ros/<node>"
    result = subprocess.run([str(exe), "--ros-args", "-p", "task:=gridworld", "-p", "obs:=state",
                             "-p", "method:=diseil", "-p", f"budget:={GRAPH_RUN_BUDGET}", "-p", "seed:=0",
                             "-p", f"out:={out}"], env=ros_env(domain), capture_output=True,
                            text=True, timeout=300, cwd=out.parent)
    assert result.returncode == 0, result.stderr[-3000:]
    return out, result, domain
