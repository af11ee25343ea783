"""Fuzzed model replies, end to end: DISEIL-LLM runs (in process, recorded to bags) against
a fake OpenAI-compatible server on 127.0.0.1 that answers every call with a reply drawn
from a catalogue of good, malformed and hostile ones, episode ids at and past 2^32
included, until the server has given ``--replies`` answers.

Every run must end as the project ends a run (completed, or stopped early with a reason);
a traceback, a crash or a run that does not end is counted and its last lines kept. Each
rejected attempt is counted by the check that refused it.

    .venv/bin/python benchmarks/reply_fuzz.py --replies 10000 --jobs 2 --out results/reply_fuzz.json
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import random
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

GOOD_LAYOUT = "0,0,4,4,1,2,2,1,3,3"


def reply_text(rng: random.Random, prompt: str) -> tuple[str, str, int]:
    """(content, finish reason, HTTP status) for one call, from the ids the prompt cites."""
    ids = [int(i) for i in re.findall(r"\bep(\d{1,9})\b", prompt)] or [0]
    a, b = rng.choice(ids), rng.choice(ids)
    huge = rng.randint(2**32 - 2, 10**10 - 1)
    kind = rng.randrange(22)
    label = {"root_cause": "wrong_turn", "phase": "navigation", "rationale": "turned away"}
    catalogue: list[tuple[str, str, int]] = [
        (json.dumps(label), "stop", 200),
        (json.dumps({**label, "root_cause": "grasp_failure"}), "stop", 200),
        ('{"root_cause": "wrong_turn", ', "stop", 200),
        (f"SELECT ep{a}\nCONFIDENCE: 70 - representative", "stop", 200),
        (f"SELECT ep{rng.randint(0, 999)}\nCONFIDENCE: 50 - uncited", "stop", 200),
        (f"BRIDGE ep{a}\nCONFIDENCE: 40 - one id", "stop", 200),
        (f"BRIDGE ep{a},ep{b} CONFIG=[{GOOD_LAYOUT}]\nCONFIDENCE: 60 - new", "stop", 200),
        (f"BRIDGE ep{a},ep{b} CONFIG=[0,0,4,6,1,1,2,2,3,3]\nCONFIDENCE: 60 - off grid", "stop", 200),
        (f"BRIDGE ep{a},ep{b} CONFIG=[0,0,4]\nCONFIDENCE: 60 - short", "stop", 200),
        (f"SELECT ep{a}\nCONFIDENCE: 150 - too sure", "stop", 200),
        ("", "stop", 200),
        ("SELECT ep1", "length", 200),
        ("".join(chr(rng.randint(0, 0x2FFF)) for _ in range(rng.randint(0, 80))), "stop", 200),
        ("[" * 1000 + "]" * 1000, "stop", 200),
        ('{"root_cause": "x", "root_cause": "y"}', "stop", 200),
        ("SELECT ep" + "9" * 5000 + "\nCONFIDENCE: 50 - long id", "stop", 200),
        (f"SELECT ep{a}\nCONFIDENCE: " + "7" * 5000, "stop", 200),
        ("\x00\x1b[2J" * 50 + "\u202e<script>", "stop", 200),
        (f"SELECT ep{huge}\nCONFIDENCE: 50 - a huge id", "stop", 200),
        (f"BRIDGE ep{a},ep{huge} CONFIG=[{GOOD_LAYOUT}]\nCONFIDENCE: 50 - huge", "stop", 200),
        ("x" * 200_000, "stop", 200),
        ("", "stop", 500),
    ]
    return catalogue[kind]


class FakeServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, seed: int) -> None:
        super().__init__(("127.0.0.1", 0), Handler)
        self.rng, self.lock, self.replies = random.Random(seed), threading.Lock(), Counter()


class Handler(BaseHTTPRequestHandler):
    server: FakeServer

    def log_message(self, *args: Any) -> None:
        pass

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))) or b"{}")
        prompt = json.dumps(body.get("messages", []))
        with self.server.lock:
            content, finish, status = reply_text(self.server.rng, prompt)
            self.server.replies["served"] += 1
            self.server.replies[f"status {status}"] += 1
        payload = {"error": {"message": "fuzzed server error"}} if status != 200 else {
            "id": "fuzz", "object": "chat.completion", "created": int(time.time()),
            "model": body.get("model", "fuzz"),
            "choices": [{"index": 0, "finish_reason": finish,
                         "message": {"role": "assistant", "content": content}}],
            "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120}}
        data = json.dumps(payload).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)


def one_run(base_url: str, seed: int, budget: int, out: Path) -> dict[str, Any]:
    settings = [f"reasoning.base_url={base_url}", "reasoning.server=vllm",
                "reasoning.use_vlm=false", "reasoning.max_retries=0",
                "reasoning.timeout_s=30", "rollouts_per_round=20", "policy.train_steps=60",
                "policy.max_train_steps=120", "heldout_limit=20"]
    cmd = [sys.executable, "-m", "diseil_ros.cli", "run", "--in-process", "--no-progress",
           "--method", "diseil-llm", "--budget", str(budget), "--seed", str(seed),
           "--out", str(out), *[a for s in settings for a in ("--set", s)]]
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "DISEIL_LLM_API_KEY": "x"}
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=env)
    except subprocess.TimeoutExpired:
        return {"seed": seed, "outcome": "did not end within 1800 s"}
    summary_path = out / "summary.json"
    if proc.returncode != 0 or "Traceback" in proc.stderr or not summary_path.is_file():
        return {"seed": seed, "outcome": f"rc {proc.returncode}", "stderr": proc.stderr[-1500:]}
    summary = json.loads(summary_path.read_text())
    checks = Counter(r["check"] for row in summary["rounds"] for r in row["rejected"])
    kinds = Counter(row["prescription_kind"] for row in summary["rounds"])
    return {"seed": seed, "outcome": summary["ended"]["status"], "rounds": len(summary["rounds"]),
            "rejected_by_check": dict(checks), "kinds": dict(kinds),
            "calls": sum((row.get("reasoning") or {}).get("calls", 0) for row in summary["rounds"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replies", type=int, default=10_000)
    parser.add_argument("--budget", type=int, default=40)
    parser.add_argument("--jobs", type=int, default=1, help="runs at once against the server")
    parser.add_argument("--out", type=Path, default=Path("results/reply_fuzz.json"))
    args = parser.parse_args()
    server = FakeServer(seed=0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base_url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    runs: list[dict[str, Any]] = []
    t0, seeds = time.perf_counter(), itertools.count()  # next() on it is atomic

    def worker(tmp: Path) -> None:  # runs one seed after another until enough replies
        while server.replies["served"] < args.replies:
            seed = next(seeds)
            runs.append(one_run(base_url, seed, args.budget, tmp / f"run{seed}"))
            print(f"seed {seed}: {runs[-1]['outcome']}, {server.replies['served']} replies so "
                  "far", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        threads = [threading.Thread(target=worker, args=(Path(tmp),)) for _ in range(args.jobs)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    server.shutdown()
    runs.sort(key=lambda r: r["seed"])
    clean = ("completed", "stopped_early")
    result = {
        "replies": server.replies["served"], "server_errors": server.replies["status 500"],
        "runs": len(runs), "runs_ended_cleanly": sum(r["outcome"] in clean for r in runs),
        "runs_not_clean": [r for r in runs if r["outcome"] not in clean],
        "rounds": sum(r.get("rounds", 0) for r in runs),
        "rejected_by_check": dict(sum((Counter(r.get("rejected_by_check", {})) for r in runs),
                                      Counter())),
        "prescription_kinds": dict(sum((Counter(r.get("kinds", {})) for r in runs), Counter())),
        "wall_seconds": time.perf_counter() - t0, "per_run": runs}
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "per_run"}, indent=2))


if __name__ == "__main__":
    main()
