import subprocess
import sys

from diseil_ros.cli import main


def test_run_prints_the_output_folder_last(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "--in-process", "--task", "gridworld", "--obs", "state", "--method",
                 "diseil", "--budget", "1", "--seed", "0", "--out", str(out), "--no-progress"])
    assert code == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == str(out)
    assert (out / "summary.json").is_file()


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    assert main(["run", "--in-process", "--budget", "-2", "--out", str(tmp_path)]) == 2
    assert "budget" in capsys.readouterr().err
    assert main(["run", "--in-process", "--task", "chess", "--out", str(tmp_path)]) == 2
    assert ("unknown task 'chess'; the tasks are: door, gridworld, lift, pusht, pusht_full, wipe"
            in capsys.readouterr().err)
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: gridworld\nrollouts: 5\n")
    assert main(["run", "--in-process", "--config", str(bad), "--out", str(tmp_path)]) == 2
    assert "rollouts" in capsys.readouterr().err


def test_console_script_is_installed():
    import shutil
    from pathlib import Path

    script = Path(sys.executable).parent / "diseil"
    assert script.exists() or shutil.which("diseil")
    result = subprocess.run([str(script), "--help"], capture_output=True, text=True, check=True)
    assert "sweep-d0" in result.stdout


# hostile command lines (issue 19): one-line errors, before any work -----------------------
def _cli(args, tmp_path):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "diseil_ros.cli", *args], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)


def test_a_set_value_that_is_not_yaml_is_a_one_line_error(tmp_path):
    result = _cli(["run", "--in-process", "--set", "seed=: :", "--out", str(tmp_path / "r")],
                  tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "--set seed" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_an_out_that_cannot_hold_a_run_is_refused_before_any_work(tmp_path):
    import os

    a_file = tmp_path / "file"
    a_file.write_text("x")
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "summary.json").write_text("{}")
    cases = {str(a_file): "is a file", str(a_file / "run"): "is a file",
             str(earlier): "already holds a run"}
    if os.geteuid() != 0:  # root may write anywhere
        cases[str(locked / "run")] = "cannot be created"
    for out, reason in cases.items():
        result = _cli(["run", "--in-process", "--budget", "1", "--out", out], tmp_path)
        assert result.returncode == 2 and reason in result.stderr, (out, result.stderr)
        assert "Traceback" not in result.stderr
    assert (earlier / "summary.json").read_text() == "{}"


def test_render_and_report_name_what_is_wrong(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "neither a run folder (round_NNN bags) nor a bench folder" in capsys.readouterr().err
    assert main(["render", str(tmp_path), "--round", "1", "--episode", "3"]) == 2
    assert "has no bag for round 1" in capsys.readouterr().err
    run = tmp_path / "run"
    assert main(["run", "--in-process", "--no-progress", "--budget", "1", "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["render", str(run), "--round", "1"]) == 2
    assert "name the failure with --episode E" in capsys.readouterr().err
    assert main(["render", str(run), "--round", "1", "--demonstration", "--episode", "4"]) == 2
    assert "holds 1 demonstration(s); there is no demonstration 4" in capsys.readouterr().err
    assert main(["render", str(run), "--round", "1", "--demonstration", "--out",
                 str(tmp_path / "x.png")]) == 2
    assert "write a .gif or an .mp4" in capsys.readouterr().err


def test_a_bench_with_an_unknown_task_stops_before_any_run(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--task", "gridworld,chess", "--out", str(out)]) == 2
    assert "unknown task 'chess'; the tasks are:" in capsys.readouterr().err
    assert not out.exists()


def test_a_namespace_that_ros_would_refuse_is_a_clear_error(tmp_path, capsys):
    import pytest

    for command in (["run", "--out", str(tmp_path / "run")], ["teach"]):
        for bad in ("station_a", "/1st", "/a b", "/a//b"):
            with pytest.raises(SystemExit) as stopped:
                main([*command, "--namespace", bad])
            assert stopped.value.code == 2
            assert f"{bad!r} is not a ROS namespace" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_command_line_cases_get_one_line_answers(tmp_path, capsys):
    """Issue 38's command-line cases: each is refused or answered in one line, no traceback."""
    import json
    import socket

    import pytest

    with pytest.raises(SystemExit) as exit_:  # --out '' meant the current folder, unsaid
        main(["run", "--in-process", "--out", ""])
    assert exit_.value.code == 2 and "an empty path" in capsys.readouterr().err
    run = tmp_path / "run"
    assert main(["run", "--in-process", "--no-progress", "--budget", "1", "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["run", "--resume", str(run), "--budget", "5", "--seed", "3"]) == 2
    assert ("--budget, --seed would be ignored, so leave them out"
            in capsys.readouterr().err)
    manifest = (run / "manifest.json").read_text()
    assert main(["run", "--resume", str(run)]) == 0  # finished: said, and nothing changes
    assert "already finished; nothing to resume" in capsys.readouterr().err
    assert (run / "manifest.json").read_text() == manifest
    assert not json.loads(manifest).get("resumes")
    assert main(["report", str(run), "--out", str(tmp_path / "no" / "such" / "r.html")]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "no").exists()
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    try:
        port = taken.getsockname()[1]
        assert main(["teach", "--port", str(port)]) == 2
        said = capsys.readouterr()
        assert f"--port {port}" in said.err and "http://" not in said.out
    finally:
        taken.close()


def test_a_damaged_bag_is_named_with_its_round_not_a_traceback(tmp_path, capsys):
    """replay and report on a truncated or garbled bag (mcap raised RecordLengthLimitExceeded
    and friends): one line that names the file and the round."""
    import shutil

    run = tmp_path / "run"
    assert main(["run", "--in-process", "--no-progress", "--budget", "2", "--out", str(run)]) == 0
    capsys.readouterr()
    for damage in ("truncate", "garble"):
        copy = tmp_path / damage
        shutil.copytree(run, copy)
        (copy / "summary.json").unlink()
        bag = sorted((copy / "round_001").glob("*.mcap"))[0]
        data = bag.read_bytes()
        if damage == "truncate":
            bag.write_bytes(data[:len(data) // 2])
        else:
            middle = len(data) // 2
            bag.write_bytes(data[:middle] + bytes(range(256)) * 4 + data[middle + 1024:])
        for command in (["replay", str(copy), "--out", str(tmp_path / f"{damage}.json")],
                        ["report", str(copy), "--out", str(tmp_path / f"{damage}.html")]):
            assert main(command) == 2, (damage, command)
            err = capsys.readouterr().err
            assert f"{bag}: the bag of round 001 is damaged" in err, (damage, command, err)
            assert "Traceback" not in err and len(err.strip().splitlines()) == 1
