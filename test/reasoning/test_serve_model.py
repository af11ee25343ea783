"""``diseil serve-model``: the bundled model served on 127.0.0.1, the line it prints points a
run's reasoning stack at it, and one reasoning round completes against it (issue 40)."""
import json
import shlex
import signal
import socket
import subprocess
import sys
import threading

from diseil_ros.reasoning.local_server import MODEL_ALIAS, free_port

CLI = [sys.executable, "-m", "diseil_ros.cli"]


def test_a_port_in_use_is_refused_before_the_model_loads():
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        port = held.getsockname()[1]
        res = subprocess.run([*CLI, "serve-model", "--port", str(port)], capture_output=True,
                             text=True, timeout=60)
    assert res.returncode == 2 and f"--port {port}: 127.0.0.1:{port} cannot be served" in res.stderr
    assert "loading" not in res.stderr


def test_a_reasoning_round_runs_against_the_served_model(tmp_path):
    port = free_port()
    server = subprocess.Popen([*CLI, "serve-model", "--port", str(port)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    guard = threading.Timer(300, server.kill)  # a hang guard: a load takes seconds
    guard.start()
    try:
        line = server.stdout.readline().strip()
        assert line, server.stderr.read()
        sets = shlex.split(line)
        assert f"reasoning.base_url=http://127.0.0.1:{port}/v1" in sets
        assert f"reasoning.pm_model={MODEL_ALIAS}" in sets
        out = tmp_path / "run"
        small = ["--set", "d0_size=10", "--set", "rollouts_per_round=20", "--set",
                 "prescribe.kappa=1"]  # one labelling call: the round, not the model, is tested
        run = subprocess.run([*CLI, "run", "--in-process", "--no-progress", "--method",
                              "a4-rule-prescription", "--budget", "1", *small, *sets, "--out",
                              str(out)], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr[-3000:]
        (row,) = json.loads((out / "summary.json").read_text())["rounds"]
        assert row["reasoning"]["calls"] >= 1 and row["prescriber"] == "representative"
        # SIGTERM, as a script stops it (an xdist worker's children ignore SIGINT, as a
        # background job's do)
        server.send_signal(signal.SIGTERM)
        assert server.wait(60) == 143, server.stderr.read()
    finally:
        guard.cancel()
        if server.poll() is None:
            server.kill()
            server.wait()
    with socket.socket() as again:  # the server it started is gone with it (no listener;
        again.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # its TIME_WAITs stay)
        again.bind(("127.0.0.1", port))
        again.listen()
