"""``diseil render``: a recorded failure or demonstration as an animated GIF or an MP4,
from its round's bag alone. Each frame is the task's picture of the recorded privileged
state, above a strip with the step, the per-step loss so far and, on a failure, t*
(the flagged step: the frame gets a red border and the animation pauses there)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from diseil_ros.analysis.episodes import RecordedEpisode, RoundBagReader
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import Task

MIN_SIDE = 320  # small task pictures (a 5 x 5 grid) are scaled up to at least this
STRIP = 84  # pixels of caption (two lines) and loss trace under the picture
CAPTION_PX = 13
T_STAR_RED = (213, 94, 0)  # Okabe-Ito vermillion: the flagged step
LOSS_BLUE = (0, 114, 178)
PAUSE_AT_T_STAR = 6  # extra frames shown at t*


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=size)


def scaled(frame: np.ndarray) -> Image.Image:
    image = Image.fromarray(np.ascontiguousarray(frame, np.uint8))
    factor = max(1, -(-MIN_SIDE // max(image.size)))
    return image.resize((image.width * factor, image.height * factor), Image.Resampling.NEAREST)


def annotate(picture: Image.Image, episode: RecordedEpisode, step: int,
             ended: bool = False) -> Image.Image:
    """The picture of ``step`` (``ended``: of the state after the last step) above its
    caption strip."""
    width = max(picture.width, 360)
    out = Image.new("RGB", (width, picture.height + STRIP), "white")
    out.paste(picture, ((width - picture.width) // 2, 0))
    draw = ImageDraw.Draw(out)
    at_t_star = episode.t_star is not None and step == episode.t_star
    if at_t_star:
        x0 = (width - picture.width) // 2
        draw.rectangle([x0, 0, x0 + picture.width - 1, picture.height - 1], outline=T_STAR_RED,
                       width=6)
        draw.text((x0 + 10, 8), f"t* = {step}", fill=T_STAR_RED, font=_font(24))
    top = picture.height
    font = _font(CAPTION_PX)
    for row, line in enumerate(caption(episode, step, ended)):
        draw.text((8, top + 4 + 18 * row), fitted(draw, line, font, width - 16), fill="black",
                  font=font)
    if episode.losses is not None and len(episode.losses) > 1:
        _loss_trace(draw, episode, step, (8, top + 44, width - 8, top + STRIP - 6))
    return out


def caption(episode: RecordedEpisode, step: int, ended: bool = False) -> list[str]:
    """The strip's two lines: what the episode is; the step and its loss."""
    if ended:
        return [episode.title(), f"the end, after {episode.length} steps"]
    line = f"t = {step} of {episode.length} steps"
    if episode.losses is not None and step < len(episode.losses):
        line += f" - loss {episode.losses[step]:.3g}"
    return [episode.title(), line]


def fitted(draw: ImageDraw.ImageDraw, text: str, font: Any, width: float) -> str:
    """``text``, or as much of it as fits in ``width`` pixels, ending in an ellipsis."""
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "…", font=font) > width:
        text = text[:-1]
    return text.rstrip() + "…"


def _loss_trace(draw: ImageDraw.ImageDraw, episode: RecordedEpisode, step: int,
                box: tuple[int, int, int, int]) -> None:
    """The episode's per-step loss as a line, the part so far drawn strong, t* marked."""
    assert episode.losses is not None
    x0, y0, x1, y1 = box
    losses = np.asarray(episode.losses, float)
    span = float(np.ptp(losses)) or 1.0
    xs = x0 + (x1 - x0) * np.arange(len(losses)) / (len(losses) - 1)
    ys = y1 - (y1 - y0) * (losses - losses.min()) / span
    points = list(zip(xs.tolist(), ys.tolist()))
    draw.line(points, fill=(190, 190, 190), width=1)
    if step > 0:
        draw.line(points[:step + 1], fill=LOSS_BLUE, width=2)
    if episode.t_star is not None:
        xt = float(xs[episode.t_star])
        draw.line([(xt, y0), (xt, y1)], fill=T_STAR_RED, width=2)
    xc = float(xs[min(step, len(xs) - 1)])
    draw.ellipse([xc - 3, ys[min(step, len(ys) - 1)] - 3, xc + 3, ys[min(step, len(ys) - 1)] + 3],
                 fill=LOSS_BLUE)


def episode_frames(task: Task, episode: RecordedEpisode,
                   stride: int = 1) -> list[tuple[Image.Image, int]]:
    """(annotated frame, how many frame times it is shown) for every ``stride``-th step
    (and t*, held, and the last step), then the state after the last step, held."""
    steps = sorted(set(range(0, episode.length, max(1, stride))) | {episode.length - 1}
                   | ({episode.t_star} if episode.t_star is not None else set()))
    pictures = task.render_frames(episode.states[steps])
    frames = [(annotate(scaled(picture), episode, step),
               1 + (PAUSE_AT_T_STAR if step == episode.t_star else 0))
              for step, picture in zip(steps, pictures)]
    if episode.final_state is not None:  # the state after the last step: how it ended
        end = scaled(task.render_frames(episode.final_state[None, :])[0])
        frames.append((annotate(end, episode, episode.length - 1, ended=True), PAUSE_AT_T_STAR))
    return frames


def write_animation(frames: list[tuple[Image.Image, int]], path: Path, fps: float) -> Path:
    """An animated GIF (a held frame is one frame shown longer), or an MP4 (OpenCV's mp4v;
    a held frame is repeated) when ``path`` ends in .mp4."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".mp4":
        import cv2

        width, height = frames[0][0].size
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (width, height))
        try:
            for frame, hold in frames:
                picture = cv2.cvtColor(np.asarray(frame), cv2.COLOR_RGB2BGR)
                for _ in range(hold):
                    writer.write(picture)
        finally:
            writer.release()
    elif path.suffix.lower() == ".gif":
        images = [f for f, _ in frames]
        images[0].save(path, save_all=True, append_images=images[1:], loop=0, optimize=True,
                       duration=[int(round(1000 * hold / fps)) for _, hold in frames])
    else:
        raise ValueError(f"{path}: write a .gif or an .mp4")
    return path


def render_recorded(run_dir: Path, round_index: int, episode: int | None,
                    demonstration: bool, out: Path | None = None, fps: float = 10.0,
                    stride: int = 1) -> Path:
    """Render one recorded episode of ``run_dir`` to ``out`` (default: next to the run,
    ``render/round_NNN_<what>.gif``); the file written."""
    reader = RoundBagReader(run_dir, round_index)
    if demonstration:
        recorded = reader.demonstration(episode or 0)
    elif episode is None:
        raise ValueError("name the failure with --episode E, or pass --demonstration")
    else:
        recorded = reader.failure(episode)
    if fps <= 0 or stride < 1:
        raise ValueError("--fps must be > 0 and --stride >= 1")
    task = make_task(reader.config.task, cameras=True)
    name = f"round_{round_index:03d}_" + (f"demonstration_{recorded.episode}" if demonstration
                                          else f"episode_{recorded.episode}") + ".gif"
    return write_animation(episode_frames(task, recorded, stride), out or run_dir / "render" / name,
                           fps)
