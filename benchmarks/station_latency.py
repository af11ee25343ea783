"""What a person at the station waits for, measured in the page itself (headless Chromium):
from a request being published by the relay's desk to the page showing it, and from a key
press to the next frame on the page (GridWorld).

    .venv/bin/python benchmarks/station_latency.py [--budget 6] [--out results/teacher/latency.json]

A GridWorld graph run with expert=teacher and `diseil teach` on their own ROS domain; the
page accepts every request and a scripted person presses the BFS expert's key at every step.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from diseil_ros.tasks import make_task


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _summary(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)
    return {"n": len(values), "median_ms": statistics.median(values),
            "p90_ms": ordered[int(0.9 * (len(ordered) - 1))], "max_ms": ordered[-1]}


def main() -> int:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=6)
    parser.add_argument("--out", type=Path, default=Path("results/teacher/latency.json"))
    args = parser.parse_args()
    env = {**os.environ, "ROS_DOMAIN_ID": str(190 + os.getpid() % 40), "PYTHONUNBUFFERED": "1"}
    port = _free_port()
    station = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "teach", "--port", str(port)],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = None
    while url is None:
        found = re.search(r"station: (\S+)", station.stdout.readline())
        url = found.group(1) if found else None
    time.sleep(1.0)
    out_dir = Path(tempfile.mkdtemp()) / "run"
    run = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--seed", "0", "--budget",
                            str(args.budget), "--out", str(out_dir), "--set", "expert=teacher"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    task = make_task("gridworld")
    arrows = [Keys.ARROW_UP, Keys.ARROW_DOWN, Keys.ARROW_LEFT, Keys.ARROW_RIGHT]
    answered, pressed = set(), set()
    try:
        driver.get(url)
        while run.poll() is None:
            view = driver.execute_script("return window.station")
            request, step = view["request"], view.get("step")
            if request["phase"] == "deciding" and request["request_id"] not in answered:
                answered.add(request["request_id"])
                driver.find_element(By.ID, "accept").click()
            elif request["phase"] == "demonstrating" and step and \
                    (step["rollout_id"], step["step"]) not in pressed:
                pressed.add((step["rollout_id"], step["step"]))
                action = int(task.expert_actions_at(np.array([step["privileged"]]))[0])
                driver.find_element(By.TAG_NAME, "body").send_keys(arrows[action])
            time.sleep(0.01)
        latency = driver.execute_script("return window.stationLatency")
    finally:
        driver.quit()
        station.terminate()
        station.wait(20)
    result = {"command": " ".join(["benchmarks/station_latency.py", *sys.argv[1:]]),
              "machine": f"{os.cpu_count()} CPUs", "budget": args.budget, "run_exit_code": run.returncode,
              "request_published_to_shown": _summary(latency["request"]),
              "key_to_next_frame": _summary(latency["key"])}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0 if run.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
