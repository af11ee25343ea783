"""Offline analysis of a real graph run, from its bags alone: the failures' and the
demonstrations' trajectories, `diseil render`, and `diseil report` opened in headless
Chromium. Set DISEIL_REPORT_SHOTS=DIR to keep screenshots and a rendered GIF there."""
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from diseil_ros.analysis.render import T_STAR_RED
from diseil_ros.analysis.run_report import SECTIONS
from diseil_ros.config import load_config
from diseil_ros.run.in_process import run_in_process_recorded
from diseil_ros.recording.decode import rows
from diseil_ros.recording.replay import read_bag, round_bags

from .conftest import headless_chromium, run_cli
from .conftest import GRAPH_RUN_BUDGET as BUDGET

SHOTS = os.environ.get("DISEIL_REPORT_SHOTS")


def test_bags_hold_every_failures_and_demonstrations_trajectory(graph_run):
    out, _, _ = graph_run
    for bag_dir in round_bags(out)[1:]:
        bag = read_bag(bag_dir)
        for f in bag["/diseil/failures"]:
            states = rows(f.states, f.state_dim)
            assert states.shape[0] == f.episode_length == len(f.actions) // f.action_dim
            assert np.array_equal(states[f.t_star], np.asarray(f.anchor_state))
        demo = bag["/diseil/demonstration"][0]
        report = bag["/diseil/round_report"][0]
        assert len(demo.step_loss) == demo.length
        assert np.mean(demo.step_loss) == pytest.approx(report.goodness)


def test_both_backends_record_the_same_trajectories(graph_run, tmp_path):
    out, _, _ = graph_run
    local = tmp_path / "local"
    run_in_process_recorded(load_config(overrides={"budget": 3, "seed": 0}), local, progress=False)
    for r in (1, 2, 3):
        graph_bag, local_bag = read_bag(out / f"round_{r:03d}"), read_bag(local / f"round_{r:03d}")
        for g, h in zip(graph_bag["/diseil/failures"], local_bag["/diseil/failures"], strict=True):
            assert g.episode_id == h.episode_id
            assert np.array_equal(g.states, h.states) and np.array_equal(g.actions, h.actions)
        g, h = graph_bag["/diseil/demonstration"][0], local_bag["/diseil/demonstration"][0]
        assert np.allclose(g.step_loss, h.step_loss, rtol=1e-6, atol=1e-9)


def test_render_a_failure_from_its_bag(graph_run, tmp_path):
    out, _, domain = graph_run
    failure = read_bag(out / "round_001")["/diseil/failures"][0]
    gif = tmp_path / "failure.gif"
    result = run_cli(["render", str(out), "--round", "1", "--episode", str(failure.episode_id),
                      "--out", str(gif)], domain)
    assert result.returncode == 0, result.stderr
    image = Image.open(gif)
    assert image.n_frames == failure.episode_length + 1  # every step, then the end state
    durations = []
    for frame in range(image.n_frames):
        image.seek(frame)
        durations.append(image.info["duration"])
        rgb = np.asarray(image.convert("RGB"))
        corner = rgb[2, rgb.shape[1] // 2]  # the top edge of the picture
        at_t_star = np.abs(corner.astype(int) - T_STAR_RED).max() < 40  # a vermillion border
        assert at_t_star == (frame == failure.t_star)
    assert durations[failure.t_star] == 7 * min(durations)  # the animation pauses at t*
    mp4 = tmp_path / "demo.mp4"
    result = run_cli(["render", str(out), "--round", "1", "--demonstration", "--out", str(mp4)],
                     domain)
    assert result.returncode == 0, result.stderr
    import cv2

    video = cv2.VideoCapture(str(mp4))
    demo = read_bag(out / "round_001")["/diseil/demonstration"][0]
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == demo.length  # no t*, no hold
    missing = run_cli(["render", str(out), "--round", "1", "--episode", "99999"], domain)
    assert missing.returncode == 2 and "flagged no failure of episode 99999" in missing.stderr
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        shutil.copy(gif, Path(SHOTS) / "failure_round1.gif")


def test_run_report_from_the_bags_alone_in_a_browser(graph_run, tmp_path):
    out, _, domain = graph_run
    run = tmp_path / "run"
    shutil.copytree(out, run)
    (run / "summary.json").unlink()  # the report reads the bags, never the summary
    result = run_cli(["report", str(run)], domain)
    assert result.returncode == 0, result.stderr
    html = run / "report.html"
    assert html.read_text().count("<section") == len(SECTIONS)
    assert "http://" not in html.read_text() and "https://" not in html.read_text()
    driver = headless_chromium()
    try:
        driver.get(html.as_uri())
        for sid in SECTIONS:
            section = driver.find_element("id", sid)
            assert section.find_element("tag name", "h2").text
        broken = driver.execute_script(
            "return Array.from(document.images).filter(i => !i.complete || !i.naturalWidth)"
            ".map(i => i.alt)")
        assert broken == []
        images = driver.execute_script("return document.images.length")
        scatters = len(driver.find_element("id", "descriptors").find_elements("tag name", "img"))
        clustered = sum(1 for b in round_bags(run)[1:] if read_bag(b)["/diseil/mode_set"][0].n_failures >= 2)
        assert scatters == clustered and images > BUDGET
        if SHOTS:
            Path(SHOTS).mkdir(parents=True, exist_ok=True)
            for sid in ("overview", "descriptors", "prescriptions", "pictures", "timings"):
                driver.execute_script(f"document.getElementById('{sid}').scrollIntoView()")
                time.sleep(0.2)
                driver.save_screenshot(str(Path(SHOTS) / f"run_report_{sid}.png"))
    finally:
        driver.quit()
