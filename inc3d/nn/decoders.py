"""Box-GCN and Shape-GCN decoder heads.

Both heads read, for each new node, its final encoder embedding ``h_i`` (the graph convolution
already gathered its neighbourhood and the CLS context), its class embedding and the scene
embedding ``E_g``; they are per-node MLPs on these GCN embeddings, so the decoding cost is linear
in the number of new nodes. The Shape head is conditioned on the layout the Box head predicted.

**Residual prediction (default).** The inputs are the robot's noisy estimates, so each head
predicts a *correction* of its input: centre ``c = c_in + sigma_c * d_c``, size
``s = s_in * exp(sigma_s * d_s)``, yaw ``a = a_in + atan2(v, 1 + u)`` and shape feature
``f = f_in + sigma_f * d_f``. The last layer starts at zero, so an untrained model reproduces its
input (the passthrough). With ``residual=False`` the heads predict absolute values from the dataset
means instead (``c = mu_c + sigma_c d_c``, ``a = atan2(v, u)``), as a graph-to-layout generator would.
"""

from __future__ import annotations

import torch
from torch import nn

from inc3d.nn.features import BOX_CODE_DIM, NodeFeaturizer


def _head(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class BoxDecoder(nn.Module):
    r"""Box-GCN head: :math:`(c, s, a)_i = \mathrm{box}_{in,i} \oplus g_b([h_i, E_{cls}, E_g, \mathrm{code}(box_{in,i})])`.

    Args:
        hidden_dim: H (node embedding and E_g width).
        class_dim: class-embedding width.
        residual: predict a correction of the input box (default) or an absolute box.

    Shapes:
        h: (n, H), cls_emb: (n, class_dim), eg: (n, H), boxes_in: (n, 7) -> boxes: (n, 7).
    """

    def __init__(self, hidden_dim: int, class_dim: int, residual: bool = True):
        super().__init__()
        self.residual = residual
        self.net = _head([2 * hidden_dim + class_dim + BOX_CODE_DIM, hidden_dim, hidden_dim, 8])
        self.reset_parameters()

    def reset_parameters(self):
        for m in self.net:
            if isinstance(m, nn.Linear):
                m.reset_parameters()
        last = self.net[-1]
        with torch.no_grad():
            if self.residual:
                last.weight.zero_()
                last.bias.zero_()
            else:
                last.bias.zero_()
                last.bias[6] = 1.0

    def forward(self, feat: NodeFeaturizer, h: torch.Tensor, cls_emb: torch.Tensor, eg: torch.Tensor,
                boxes_in: torch.Tensor) -> torch.Tensor:
        d = self.net(torch.cat([h, cls_emb, eg, feat.box_code(boxes_in)], dim=1))
        if self.residual:
            centre = boxes_in[:, :3] + d[:, :3] * feat.centre_std
            size = boxes_in[:, 3:6] * torch.exp(d[:, 3:6] * feat.log_size_std)
            yaw = boxes_in[:, 6] + torch.atan2(d[:, 7], 1.0 + d[:, 6])
        else:
            centre = feat.centre_mean + d[:, :3] * feat.centre_std
            size = torch.exp(feat.log_size_mean + d[:, 3:6] * feat.log_size_std)
            yaw = torch.atan2(d[:, 7], d[:, 6])
        return torch.cat([centre, size, yaw[:, None]], dim=1)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(residual={self.residual})"


class ShapeDecoder(nn.Module):
    r"""Shape-GCN head: :math:`f_i = f_{in,i} \oplus g_f([h_i, E_{cls}, E_g, \mathrm{code}(\hat{box}_i), \mathrm{code}(f_{in,i})])`.

    Conditioned on the *predicted* layout ``boxes`` from :class:`BoxDecoder`.

    Args:
        hidden_dim: H.
        class_dim: class-embedding width.
        feature_dim: D, the shape-feature length.
        residual: predict a correction of the input feature (default) or an absolute feature.

    Shapes:
        h: (n, H), cls_emb: (n, class_dim), eg: (n, H), boxes: (n, 7), features_in: (n, D)
        (NaN = unknown) -> features: (n, D).
    """

    def __init__(self, hidden_dim: int, class_dim: int, feature_dim: int, residual: bool = True):
        super().__init__()
        self.residual = residual
        self.net = _head([2 * hidden_dim + class_dim + BOX_CODE_DIM + feature_dim, hidden_dim, hidden_dim,
                          feature_dim])
        self.reset_parameters()

    def reset_parameters(self):
        for m in self.net:
            if isinstance(m, nn.Linear):
                m.reset_parameters()
        last = self.net[-1]
        with torch.no_grad():
            last.bias.zero_()
            if self.residual:
                last.weight.zero_()

    def forward(self, feat: NodeFeaturizer, h: torch.Tensor, cls_emb: torch.Tensor, eg: torch.Tensor,
                boxes: torch.Tensor, features_in: torch.Tensor) -> torch.Tensor:
        f_code = feat.feature_code(features_in)
        d = self.net(torch.cat([h, cls_emb, eg, feat.box_code(boxes), f_code], dim=1))
        base = f_code if self.residual else torch.zeros_like(f_code)
        return feat.feature_mean + (base + d) * feat.feature_std

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(residual={self.residual})"
