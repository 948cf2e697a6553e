"""The motion classifier network of the thesis (Fig. 3.7, Table 3.1), as a PyTorch module.

Four Conv1D layers, each followed by BatchNorm and LeakyReLU, capture local structure
(corners, turning); two GRU layers the global one; two Dropout layers regularise; a linear
head gives one logit per class (:data:`autocomplete3d.types.SHAPES` order). Softmax is left
to the caller (the loss takes logits; inference applies a calibrated temperature first).

Unlike the thesis the network is configurable and small (tens of thousands of parameters):
the second and fourth convolutions have stride 2, so the GRU runs over ``n / 4`` steps,
which makes training and batch-1 inference several times cheaper at no loss of accuracy on
200-sample inputs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class NetworkConfig:
    """Sizes of :class:`MotionNet`.

    Parameters
    ----------
    in_channels : int
        Input channels ``c`` (3 velocity channels in the thesis).
    conv_channels : int
        Channels of each of the four Conv1D layers.
    kernel_size : int
        Odd Conv1D kernel size.
    hidden_size : int
        Hidden size of both GRU layers.
    dropout : float
        Probability of each of the two Dropout layers, in [0, 1).
    n_classes : int
        Number of output logits.
    negative_slope : float
        LeakyReLU slope for negative inputs.
    """

    in_channels: int = 5
    conv_channels: int = 32
    kernel_size: int = 5
    hidden_size: int = 48
    dropout: float = 0.2
    n_classes: int = 3
    negative_slope: float = 0.01

    def __post_init__(self) -> None:
        for name in ("in_channels", "conv_channels", "kernel_size", "hidden_size", "n_classes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be odd, got {self.kernel_size}")
        if self.n_classes < 2:
            raise ValueError(f"n_classes must be >= 2, got {self.n_classes}")
        if not 0.0 <= float(self.dropout) < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout!r}")
        if not 0.0 <= float(self.negative_slope) < 1.0:
            raise ValueError(f"negative_slope must be in [0, 1), got {self.negative_slope!r}")

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        return asdict(self)


class MotionNet(nn.Module):
    """Conv1D x4 (BatchNorm, LeakyReLU) -> Dropout -> GRU x2 -> Dropout -> Linear.

    Input ``(b, n, c)`` float32 (time-major, as the features); output ``(b, n_classes)``
    logits.
    """

    def __init__(self, config: NetworkConfig | None = None) -> None:
        super().__init__()
        self.config = config or NetworkConfig()
        cfg = self.config
        layers: list[nn.Module] = []
        c_in = cfg.in_channels
        for i in range(4):
            layers += [
                nn.Conv1d(
                    c_in,
                    cfg.conv_channels,
                    cfg.kernel_size,
                    stride=2 if i in (1, 3) else 1,
                    padding=cfg.kernel_size // 2,
                    bias=False,  # BatchNorm follows
                ),
                nn.BatchNorm1d(cfg.conv_channels),
                nn.LeakyReLU(cfg.negative_slope),
            ]
            c_in = cfg.conv_channels
        self.conv = nn.Sequential(*layers)
        self.dropout1 = nn.Dropout(cfg.dropout)
        self.gru = nn.GRU(cfg.conv_channels, cfg.hidden_size, num_layers=2, batch_first=True)
        self.dropout2 = nn.Dropout(cfg.dropout)
        self.head = nn.Linear(cfg.hidden_size, cfg.n_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(b, n_classes)`` of inputs ``(b, n, c)``."""
        if x.dim() != 3 or x.shape[2] != self.config.in_channels:
            raise ValueError(
                f"input must be (b, n, {self.config.in_channels}), got {tuple(x.shape)}"
            )
        return self.recurrent(self.conv(x.transpose(1, 2)).transpose(1, 2))

    def recurrent(self, h: torch.Tensor) -> torch.Tensor:
        """Logits ``(b, n_classes)`` of the convolutions' output ``(b, m, conv_channels)``."""
        _, h_n = self.gru(self.dropout1(h))
        return self.head(self.dropout2(h_n[-1]))


class _Conv2dNet(nn.Module):
    """A :class:`MotionNet` with its 1-D convolutions run as 2-D ones of height 1."""

    def __init__(self, net: MotionNet) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for m in net.conv:
            if isinstance(m, nn.Conv1d):
                c = nn.Conv2d(m.in_channels, m.out_channels, (1, m.kernel_size[0]),
                              stride=(1, m.stride[0]), padding=(0, m.padding[0]), bias=False)
                c.weight = nn.Parameter(m.weight.detach().unsqueeze(2).clone())
                m = c
            elif isinstance(m, nn.BatchNorm1d):
                bn = nn.BatchNorm2d(m.num_features, eps=m.eps, momentum=m.momentum)
                bn.load_state_dict(m.state_dict())
                m = bn
            layers.append(m)
        self.conv = nn.Sequential(*layers)
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.conv(x.transpose(1, 2).unsqueeze(2)).squeeze(2).transpose(1, 2)
        return self.net.recurrent(h)


def conv_as_2d(net: MotionNet) -> nn.Module:
    """The same network, in eval mode, with its 1-D convolutions as 2-D ones of height 1
    (the same numbers, to float rounding), for export: ONNX Runtime runs 2-D convolutions
    in its blocked-layout kernels, which are faster on this network than its 1-D ones."""
    if not isinstance(net, MotionNet):
        raise TypeError(f"expected a MotionNet, got {type(net).__name__}")
    return _Conv2dNet(net.eval()).eval()


def count_parameters(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)
