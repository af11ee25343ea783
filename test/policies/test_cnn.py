"""The CNN's patch formulation is the conv network it replaces: the same parameters, the
same initialisation and the same function of the image."""
import numpy as np
import pytest
import torch
from torch import nn

from diseil_ros.policies import PolicyConfig
from diseil_ros.policies.cnn import CNNPolicy, PatchConv, cut_patches


def _conv_network(policy: CNNPolicy) -> nn.Module:
    """The network CNNPolicy computes, written with nn.Conv2d on the image."""
    channels, height, width = policy.obs_shape
    h, p = policy.config.hidden, policy.patch
    positions = (height // p) * (width // p)
    return nn.Sequential(nn.Conv2d(channels, 16, kernel_size=p, stride=p), nn.ReLU(), nn.Flatten(),
                         nn.Linear(16 * positions, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                         nn.Linear(h, policy.n_actions))


def test_cut_patches_lays_each_patch_out_like_a_conv_kernel():
    images = torch.arange(2 * 3 * 6 * 6, dtype=torch.float32).reshape(2, 3, 6, 6)
    patches = cut_patches(images, 3)
    assert patches.shape == (2, 4, 27)
    assert torch.equal(patches[1, 1], images[1, :, 0:3, 3:6].reshape(-1))  # row 0, column 1
    assert torch.equal(patches[0, 2], images[0, :, 3:6, 0:3].reshape(-1))  # row 1, column 0
    with pytest.raises(ValueError, match="multiple of the patch"):
        cut_patches(torch.zeros(1, 3, 7, 6), 3)


def test_patch_conv_equals_conv2d():
    torch.manual_seed(0)
    conv = nn.Conv2d(3, 16, kernel_size=3, stride=3)
    patch = PatchConv(3, 16, kernel_size=3, stride=3)
    patch.load_state_dict(conv.state_dict())
    images = torch.rand(5, 3, 27, 27)
    expected = conv(images).flatten(2).transpose(1, 2)  # (B, positions, channels)
    assert torch.allclose(patch(cut_patches(images, 3)), expected, atol=1e-6)


def test_cnn_initialises_to_the_conv_network(gridworld):
    """Same seed -> the conv network's parameters (the dense layer's columns permuted to
    the patch order) and the same logits on images."""
    cfg = PolicyConfig(hidden=32, train_steps=1)
    policy = CNNPolicy(gridworld.observation_shape("image"), gridworld.n_actions, cfg)
    torch.manual_seed(7)
    ours = policy.build()
    torch.manual_seed(7)
    reference = _conv_network(policy)
    pixels = np.random.default_rng(0).integers(0, 256, (6, *policy.obs_shape), dtype=np.uint8)
    with torch.no_grad():
        expected = reference(torch.as_tensor(pixels, dtype=torch.float32) / 255.0)
        got = ours(policy.tensor(pixels))
    assert torch.allclose(got, expected, atol=1e-5)
    assert torch.equal(ours[0][0].weight, reference[0].weight)
