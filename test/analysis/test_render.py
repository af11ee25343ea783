"""The caption strip of ``diseil render``'s frames: the step and its loss on a line of
their own, never cut; a title too long for the frame ends in an ellipsis."""
from types import SimpleNamespace

import numpy as np
from PIL import Image, ImageDraw

from diseil_ros.analysis.render import CAPTION_PX, STRIP, _font, annotate, caption, fitted


def _episode(title):
    return SimpleNamespace(title=lambda: title, length=20, t_star=3,
                           losses=np.full(20, 2.15e-05))


def test_the_loss_is_never_cut_and_a_long_title_is_shortened_to_fit():
    episode = _episode("failure of episode 4294967295, round 17, gridworld state, " * 3)
    lines = caption(episode, 3)
    assert lines[1] == "t = 3 of 20 steps - loss 2.15e-05"
    frame = annotate(Image.new("RGB", (360, 360), "white"), episode, 3)
    assert frame.size == (360, 360 + STRIP)
    draw, font = ImageDraw.Draw(frame), _font(CAPTION_PX)
    assert draw.textlength(lines[1], font=font) <= 360 - 16
    short = fitted(draw, lines[0], font, 360 - 16)
    assert short.endswith("…") and draw.textlength(short, font=font) <= 360 - 16
    assert fitted(draw, "round 2", font, 344) == "round 2"
    assert caption(episode, 19, ended=True)[1] == "the end, after 20 steps"
