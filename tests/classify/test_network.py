"""MotionNet: shapes, configurability, size and validation."""

from __future__ import annotations

import pytest
import torch

from autocomplete3d.classify.network import MotionNet, NetworkConfig, conv_as_2d, count_parameters


@pytest.mark.parametrize("batch, length, channels", [(1, 200, 3), (7, 200, 5), (2, 64, 5)])
def test_output_shape(batch, length, channels):
    torch.manual_seed(0)
    net = MotionNet(NetworkConfig(in_channels=channels, conv_channels=8, hidden_size=8)).eval()
    out = net(torch.randn(batch, length, channels))
    assert out.shape == (batch, 3)
    assert torch.all(torch.isfinite(out))


def test_architecture_follows_the_thesis():
    net = MotionNet()
    kinds = [type(m).__name__ for m in net.modules()]
    assert kinds.count("Conv1d") == 4
    assert kinds.count("BatchNorm1d") == 4
    assert kinds.count("LeakyReLU") == 4
    assert kinds.count("Dropout") == 2
    assert net.gru.num_layers == 2


def test_default_network_is_small():
    n = count_parameters(MotionNet())
    assert 5_000 < n < 250_000  # float32: well under 1 MB


def test_batch_independent_in_eval_mode():
    torch.manual_seed(1)
    net = MotionNet(NetworkConfig(conv_channels=8, hidden_size=8)).eval()
    x = torch.randn(4, 200, 5)
    with torch.no_grad():
        torch.testing.assert_close(net(x)[2:3], net(x[2:3]), atol=1e-5, rtol=1e-5)


def test_dropout_only_in_training_mode():
    torch.manual_seed(2)
    net = MotionNet(NetworkConfig(conv_channels=8, hidden_size=8, dropout=0.5))
    x = torch.randn(4, 200, 5)
    net.eval()
    with torch.no_grad():
        assert torch.equal(net(x), net(x))
    net.train()
    with torch.no_grad():
        assert not torch.equal(net(x), net(x))


def test_gradients_reach_the_first_layer():
    net = MotionNet(NetworkConfig(conv_channels=8, hidden_size=8))
    loss = torch.nn.functional.cross_entropy(net(torch.randn(3, 200, 5)), torch.tensor([0, 1, 2]))
    loss.backward()
    assert net.conv[0].weight.grad is not None and net.conv[0].weight.grad.abs().sum() > 0


def test_wrong_input_shape():
    net = MotionNet(NetworkConfig(in_channels=3))
    with pytest.raises(ValueError, match="input must be"):
        net(torch.randn(2, 200, 5))


@pytest.mark.parametrize(
    "kwargs, word",
    [({"kernel_size": 4}, "kernel_size"), ({"hidden_size": 0}, "hidden_size"),
     ({"dropout": 1.0}, "dropout"), ({"n_classes": 1}, "n_classes"), ({"in_channels": 2.5}, "in_channels")],
)  # fmt: skip
def test_config_rejects_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        NetworkConfig(**kwargs)


def _trained_like(net: MotionNet) -> MotionNet:
    """``net`` with BatchNorm statistics and affine parameters away from their defaults."""
    g = torch.Generator().manual_seed(1)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            n = m.num_features
            m.running_mean.copy_(torch.randn(n, generator=g))
            m.running_var.copy_(torch.rand(n, generator=g) + 0.5)
            m.weight.data.copy_(torch.randn(n, generator=g))
            m.bias.data.copy_(torch.randn(n, generator=g))
    return net.eval()


@pytest.mark.parametrize("length", [200, 63])
def test_conv_as_2d_gives_the_same_logits(length):
    torch.manual_seed(0)
    net = _trained_like(MotionNet(NetworkConfig(in_channels=5, conv_channels=8, hidden_size=8)))
    x = torch.randn(4, length, 5)
    two_d = conv_as_2d(net)
    kinds = [type(m).__name__ for m in two_d.conv]
    assert kinds.count("Conv2d") == 4 and "Conv1d" not in kinds
    torch.testing.assert_close(two_d(x), net(x), atol=1e-5, rtol=1e-5)


def test_conv_as_2d_rejects_other_modules():
    with pytest.raises(TypeError, match="MotionNet"):
        conv_as_2d(torch.nn.Linear(2, 2))
