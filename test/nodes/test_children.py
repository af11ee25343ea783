"""Node processes forked from the coordinator: held and released, exit codes, titles, and a
held node that outlives nothing.

Each scenario runs in a fresh interpreter, as a coordinator does: this test process has
loaded rclpy by the time it collects the node tests, and no process may fork nodes then.
"""
import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from .conftest import wait_for

FAKE_NODE = textwrap.dedent("""
    import json, os, sys, time

    IMPORTED_ON = sorted(os.sched_getaffinity(0))

    def main(argv):
        out = argv[argv.index("--out") + 1]
        with open(out + ".tmp", "w") as f:  # moved into place whole: ran() never reads half
            json.dump({"argv": argv, "parent": os.environ.get("DISEIL_COORDINATOR_PID"),
                       "imported_on": IMPORTED_ON, "runs_on": sorted(os.sched_getaffinity(0))}, f)
        os.replace(out + ".tmp", out)
        print("fake node ran", flush=True)
        if "--exit" in argv:
            sys.exit(int(argv[argv.index("--exit") + 1]))
        if "--raise" in argv:
            raise RuntimeError("the fake node failed")
        if "--sleep" in argv:
            time.sleep(60)
""")

PRELUDE = textwrap.dedent("""
    import json, os, signal, sys, time
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    from diseil_ros.nodes.workarounds.fork import ForkedNode, can_fork, read_in_child
    TMP = Path(sys.argv[1])
    assert can_fork()

    def start(name, *args, held=False):
        command = [sys.executable, "-m", "fake_node", *args, "--out", str(TMP / f"{name}.json")]
        return ForkedNode("fake_node", command, TMP / f"{name}.log", held=held)

    def ran(name):
        path = TMP / f"{name}.json"
        return json.loads(path.read_text()) if path.exists() else None

    def log(name):
        return (TMP / f"{name}.log").read_text()

    def report(**values):
        print(json.dumps(values), flush=True)
""")


def scenario(tmp_path: Path, body: str) -> dict:
    """Run PRELUDE + body in a new interpreter; the dict its last report() printed."""
    (tmp_path / "fake_node.py").write_text(FAKE_NODE)
    script = tmp_path / "scenario.py"
    script.write_text(PRELUDE + textwrap.dedent(body))
    result = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_a_forked_node_runs_main_with_its_arguments_and_exits_zero(tmp_path):
    out = scenario(tmp_path, """
        node = start("plain", "--ros-args")
        report(code=node.wait(30), ran=ran("plain"), log=log("plain"), me=os.getpid())
    """)
    assert out["code"] == 0
    assert out["ran"]["argv"][:2] == ["fake_node", "--ros-args"]
    assert out["ran"]["parent"] == str(out["me"])
    assert out["log"] == "fake node ran\n"


def test_exit_codes_are_the_ones_a_new_interpreter_would_give(tmp_path):
    out = scenario(tmp_path, """
        exiting, failing, sleeping = start("e", "--exit", "3"), start("f", "--raise"), start("s", "--sleep")
        codes = [exiting.wait(30), failing.wait(30)]
        while ran("s") is None:
            time.sleep(0.05)
        sleeping.kill()
        report(codes=codes + [sleeping.wait(10)], failing_log=log("f"))
    """)
    assert out["codes"] == [3, 1, -signal.SIGKILL]
    assert "RuntimeError: the fake node failed" in out["failing_log"]


def test_a_held_node_shows_as_the_node_and_starts_only_when_released(tmp_path):
    out = scenario(tmp_path, """
        node = start("held", held=True)
        time.sleep(0.5)
        before = dict(alive=node.poll() is None, ran=ran("held") is not None,
                      title=Path(f"/proc/{node.pid}/cmdline").read_bytes().replace(b"\\0", b" ").decode(),
                      comm=Path(f"/proc/{node.pid}/comm").read_text().strip())
        node.release()
        report(before=before, code=node.wait(30), ran=ran("held"), cores=sorted(os.sched_getaffinity(0)))
    """)
    assert out["before"]["alive"] and not out["before"]["ran"]
    cores = out["cores"]
    assert out["ran"]["imported_on"] == (cores[1:] if len(cores) > 1 else cores), \
        "a released node loads beside the first core"
    assert out["ran"]["runs_on"] == cores
    assert out["before"]["title"].startswith("python -m fake_node --out ")
    assert out["before"]["comm"] == "fake_node"
    assert out["code"] == 0


def test_a_held_node_that_is_not_started_ends_without_running(tmp_path):
    out = scenario(tmp_path, """
        node = start("cancelled", held=True)
        node.release(start=False)
        report(code=node.wait(10), ran=ran("cancelled") is not None)
    """)
    assert out == {"code": 0, "ran": False}


def test_held_nodes_end_when_their_parent_is_gone(tmp_path):
    """Two held nodes and a parent that dies: neither may wait for it forever (each closes
    the other's hold pipe, so both read end-of-file)."""
    out = scenario(tmp_path, """
        nodes = [start("a", held=True), start("b", held=True)]
        report(pids=[n.pid for n in nodes])
        os._exit(0)
    """)

    def gone(pid: int) -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1].startswith("Z")
        except FileNotFoundError:
            return True

    wait_for(lambda: all(gone(p) for p in out["pids"]), 10, "the held nodes to end")
    assert not (tmp_path / "a.json").exists() and not (tmp_path / "b.json").exists()


def test_read_in_child_hands_back_the_result_and_reports_a_child_that_failed(tmp_path):
    out = scenario(tmp_path, """
        child_pid = read_in_child(lambda: {"pid": os.getpid()})["pid"]
        try:
            read_in_child(lambda: 1 / 0)
            failure = None
        except ChildProcessError as err:
            failure = str(err)
        report(child_pid=child_pid, me=os.getpid(), failure=failure, can_fork=can_fork())
    """)
    assert out["child_pid"] != out["me"] and out["can_fork"]
    assert "no reply" in out["failure"]


def test_rclpy_loaded_means_no_more_forking():
    script = ("from diseil_ros.nodes.workarounds.fork import can_fork; assert can_fork(); "
              "import rclpy; assert not can_fork()")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
