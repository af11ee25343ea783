import json

import pytest

from diseil_ros.analysis.aggregate import UnfairComparison, ahead_of_all, aggregate, check_fairness
from diseil_ros.analysis.bench import Job, run_bench
from diseil_ros.analysis.report import paired_markdown, table_markdown


def _summary(method, seed, final, d0="aa", heldout="hh", used=2, stopped=None):
    return {"task": "gridworld", "obs": "state", "budget": 2, "method": method, "seed": seed,
            "d0_size": 20, "initial_success_rate": 0.5, "final_success_rate": final,
            "success_curve": [0.5, final], "demonstrations_used": used, "stopped_early": stopped,
            "total_expert_steps": 5 * used,
            "wall_seconds": 1.0, "rounds": [{"goodness": 1.0, "n_failures": 3}],
            "fairness": {"d0_sha": d0, "heldout_sha": heldout, "expert": "e", "policy": "p"}}


def test_mean_se_and_bold_best_with_ties():
    runs = [_summary("diseil", 0, 0.8), _summary("diseil", 1, 0.9),
            _summary("safedagger", 0, 0.9), _summary("safedagger", 1, 0.8)]
    results = aggregate(runs)
    stats = results["gridworld/state/B2"]["methods"]["diseil"]
    assert stats["mean"] == pytest.approx(85.0) and stats["se"] == pytest.approx(5.0)
    table = table_markdown(results)
    assert "**" not in table  # a tie: neither is ahead, so neither is called best


def test_the_table_names_its_commit_and_says_when_runs_mix_commits():
    runs = [_summary("diseil", seed, 0.8) for seed in range(2)]
    for run in runs:
        run["versions"] = {"diseil_ros": "abc123"}
    assert "Every run at diseil_ros abc123." in table_markdown(aggregate(runs))
    runs[1]["versions"] = {"diseil_ros": "def456-dirty"}
    assert aggregate(runs)["gridworld/state/B2"]["commits"] == ["abc123", "def456-dirty"]
    assert "several commits" in table_markdown(aggregate(runs))


def test_paired_differences_against_diseil_and_what_counts_as_best():
    """Per-seed finals: DISEIL 80, 90, 70; A2 76, 84, 66 (behind on every seed: -4, -6, -4
    -> -4.67 ± 0.67); Safe 90, 70, 80 (+10, -20, +10 -> 0.0 ± 10.0, won 2 of 3)."""
    finals = {"diseil": (0.8, 0.9, 0.7), "a2-random": (0.76, 0.84, 0.66),
              "safedagger": (0.9, 0.7, 0.8)}
    runs = [_summary(m, seed, f) for m, fs in finals.items() for seed, f in enumerate(fs)]
    results = aggregate(runs)["gridworld/state/B2"]["methods"]
    a2 = results["a2-random"]["paired_vs_diseil"]
    assert a2["mean"] == pytest.approx(-14 / 3) and a2["se"] == pytest.approx(2 / 3)
    assert (a2["won"], a2["lost"], a2["n"]) == (0, 3, 3)
    safe = results["safedagger"]["paired_vs_diseil"]
    assert safe["mean"] == pytest.approx(0.0, abs=1e-9) and safe["se"] == pytest.approx(10.0)
    assert (safe["won"], safe["n"]) == (2, 3)
    # DISEIL leads A2 beyond 2 s.e. but not Safe: nobody is bold
    assert not ahead_of_all("diseil", results)
    two = {m: results[m] for m in ("diseil", "a2-random")}
    assert ahead_of_all("diseil", two) and not ahead_of_all("a2-random", two)
    text = paired_markdown(aggregate(runs))
    assert "-4.7±0.7 (0/3)" in text and "+0.0±10.0 (2/3)" in text and "Expert steps" in text


def test_fairness_checks_catch_a_different_d0_heldout_or_budget():
    with pytest.raises(UnfairComparison, match="D0"):
        check_fairness([_summary("diseil", 0, 0.8), _summary("safedagger", 0, 0.8, d0="bb")])
    with pytest.raises(UnfairComparison, match="held-out"):
        check_fairness([_summary("diseil", 0, 0.8), _summary("safedagger", 0, 0.8, heldout="x")])
    with pytest.raises(UnfairComparison, match="spent 1 of 2"):
        check_fairness([_summary("diseil", 0, 0.8, used=1)])
    check_fairness([_summary("diseil", 0, 0.8, used=1, stopped="round 2: no failure")])


def test_fairness_checks_the_budget_in_its_unit():
    steps = {**_summary("diseil", 0, 0.8), "budget": 10, "budget_unit": "expert_steps"}
    check_fairness([steps])  # 2 demonstrations of 5 steps: 10 of 10
    with pytest.raises(UnfairComparison, match="spent 15 of 10 expert_steps"):
        check_fairness([{**steps, "total_expert_steps": 15}])
    with pytest.raises(UnfairComparison, match="count their budget in"):
        check_fairness([steps, _summary("a2-random", 0, 0.8)])
    timed = {**_summary("diseil", 0, 0.8), "budget": 20, "budget_unit": "teacher_seconds",
             "rounds": [{"timings": {"teacher_seconds": 12.0}}, {"timings": {"teacher_seconds": 9.0}}]}
    check_fairness([timed])  # 21 s of 20: the last demonstration ran over by 1 s
    short = {**timed, "rounds": [{"timings": {"teacher_seconds": 12.0}}]}
    with pytest.raises(UnfairComparison, match="spent 12 of 20 teacher_seconds"):
        check_fairness([short])


def test_bench_runs_the_grid_and_resumes(tmp_path, monkeypatch):
    jobs = [Job("gridworld", "state", m, s, 1) for m in ("diseil", "a2-random") for s in range(2)]
    monkeypatch.setenv("DISEIL_BENCH_TINY", "1")
    run_bench(jobs, tmp_path, workers=2)
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["gridworld/state/B1"]["methods"]) == {"diseil", "a2-random"}
    assert (tmp_path / "table.md").is_file() and (tmp_path / "goodness.md").is_file()
    assert list(tmp_path.glob("curve_*.png"))
    stamp = (tmp_path / "runs" / jobs[0].name / "summary.json").stat().st_mtime_ns
    run_bench(jobs, tmp_path, workers=2)  # everything is done: nothing reruns
    assert (tmp_path / "runs" / jobs[0].name / "summary.json").stat().st_mtime_ns == stamp
    more = jobs + [Job("gridworld", "state", "a3-greedy", 0, 1)]
    results = run_bench(more, tmp_path, aggregate_only=True)  # runs nothing new
    assert not (tmp_path / "runs" / more[-1].name).exists()
    assert set(results["gridworld/state/B1"]["methods"]) == {"diseil", "a2-random"}


def test_a_failing_job_is_named_and_the_others_are_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("DISEIL_BENCH_TINY", "1")
    good, bad = Job("gridworld", "state", "a2-random", 0, 1), Job("gridworld", "state", "a2-random", 0, -1)
    named = r"1 of 2 runs failed \(gridworld-state-a2-random-B-1-s0: \w+Error: .*budget"
    with pytest.raises(RuntimeError, match=named):
        run_bench([good, bad], tmp_path, workers=2)
    assert (tmp_path / "runs" / good.name / "summary.json").is_file()
    assert not (tmp_path / "results.json").exists()  # nothing aggregated from a partial grid


def test_a_job_in_a_fresh_process_reports_its_error_and_how_its_process_ended(tmp_path,
                                                                              monkeypatch):
    """The graph bench's runner: each job in a spawned process of its own. An error comes
    back by its type and message; a process that dies sends nothing and is reported by the
    signal that ended it, and the next job still runs (no pool to break)."""
    import multiprocessing
    import os
    import signal
    import threading
    import time

    from diseil_ros.analysis.bench_jobs import run_job_in_fresh_process

    monkeypatch.setenv("DISEIL_BENCH_TINY", "1")
    with pytest.raises(RuntimeError, match=r"ConfigError: .*budget"):
        run_job_in_fresh_process(Job("gridworld", "state", "a2-random", 0, -1), str(tmp_path),
                                 graph=False)

    def kill_the_job_process():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            for child in multiprocessing.active_children():
                if child.name.startswith("diseil-bench-") and child.pid:
                    os.kill(child.pid, signal.SIGKILL)
                    return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_job_process)
    killer.start()
    job = Job("gridworld", "state", "a2-random", 0, 1)
    with pytest.raises(RuntimeError, match="ended with SIGKILL and sent no result"):
        run_job_in_fresh_process(job, str(tmp_path), graph=False)
    killer.join()
    assert run_job_in_fresh_process(job, str(tmp_path), graph=False)[0] == job.name
    assert (tmp_path / job.name / "summary.json").is_file()


def test_a_bench_report_without_the_runs_says_what_it_could_not_compute(tmp_path, monkeypatch):
    import shutil

    from diseil_ros.analysis.bench_report import FROM_RUNS, write_bench_report

    monkeypatch.setenv("DISEIL_BENCH_TINY", "1")
    run_bench([Job("gridworld", "state", m, 0, 2) for m in ("diseil", "a2-random")],
              tmp_path / "bench", workers=2)
    whole = write_bench_report(tmp_path / "bench").read_text()
    assert "Not computed" not in whole and "k = 2 (% of clustered)" in whole
    copy = tmp_path / "copied"
    shutil.copytree(tmp_path / "bench", copy, ignore=shutil.ignore_patterns("runs"))
    without = write_bench_report(copy).read_text()
    assert without.count("Not computed: the runs are not in this folder") == len(FROM_RUNS)
    assert "Table 1" in without and "DISEIL (ours)" in without  # from results.json alone
