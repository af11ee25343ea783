"""Malformed messages are refused with the field named, never with numpy's own words."""
from types import SimpleNamespace

import numpy as np
import pytest

from diseil_ros.recording.decode import image_array, rows, unpack_actions, unpack_observations


def _image(height, width, n_bytes, encoding="rgb8"):
    return SimpleNamespace(height=height, width=width, encoding=encoding, data=bytes(n_bytes))


def test_a_well_formed_image_is_read_channels_first():
    assert image_array(_image(2, 3, 18)).shape == (3, 2, 3)


@pytest.mark.parametrize("height, width, n_bytes", [(2, 3, 17), (2, 3, 0), (10**4, 10**4, 3)])
def test_an_image_whose_data_does_not_fill_it_is_refused_by_size(height, width, n_bytes):
    with pytest.raises(ValueError, match=f"image of {height} x {width} holds"):
        image_array(_image(height, width, n_bytes))


def test_an_image_in_another_encoding_is_refused():
    with pytest.raises(ValueError, match="expected rgb8"):
        image_array(_image(2, 3, 18, "bgr8"))


def test_images_of_different_sizes_are_refused():
    batch = SimpleNamespace(images=[_image(2, 3, 18), _image(3, 3, 27)], state=[], state_dim=0)
    with pytest.raises(ValueError, match="images of different sizes"):
        unpack_observations(batch)


@pytest.mark.parametrize("state, dim, match", [
    ([0.0] * 7, 3, "7 state values do not make rows of state_dim 3"),
    ([0.0] * 4, 0, "4 state values with state_dim 0")])
def test_states_that_do_not_make_rows_are_refused(state, dim, match):
    with pytest.raises(ValueError, match=match):
        unpack_observations(SimpleNamespace(images=[], state=state, state_dim=dim))


def test_rows_and_actions_name_their_widths():
    assert unpack_observations(SimpleNamespace(images=[], state=[1.0] * 6, state_dim=3)).shape == (2, 3)
    with pytest.raises(ValueError, match="5 values do not form rows of 2"):
        rows(np.zeros(5), 2)
    with pytest.raises(ValueError, match="5 action values do not make rows of 7"):
        unpack_actions(np.zeros(5), 7)
