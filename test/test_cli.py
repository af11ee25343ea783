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
