"""Box-GCN and Shape-GCN decoder heads.

Both heads read, for each new node, its final encoder embedding ``h_i`` (the graph convolution
already gathered its neighbourhood and the CLS context), its class embedding and the scene
embedding ``E_g``; they are per-node MLPs on these GCN embeddings, so the decoding cost is linear
in the number of new nodes. The Shape head is conditioned on the layout the Box head predicted.

**Residual prediction (default).** The inputs are the robot's noisy estimates, so each head
predicts a *correction* of its input: centre ``c = c_in + step_c * d_c`` (``step_c`` in metres,
default 0.1), size ``s = s_in * exp(step_s * d_s)`` (default 0.1) and shape feature
``f = f_in + sigma_f * d_f``. The steps are of the order of the robot's noise, not of the room,
so that a unit of network output is a plausible correction. The last layer
starts at zero, so an untrained model reproduces its input (the passthrough). With
``residual=False`` the heads predict absolute values from the dataset means instead
(``c = mu_c + sigma_c d_c``), as a graph-to-layout generator would.

**Yaw.** With ``yaw_bins = K > 0`` (default 24, i.e. 15 degree bins centred on multiples of
360/K degrees) the Box head classifies the yaw into a bin and regresses a residual per bin:
``a = centre[k*] + 0.5 * width * tanh(r[k*])``, ``k* = argmax logits``. Bins make the
orientation priors of furniture (walls, multiples of 90 degrees) trivial to learn; the loss is a
cross-entropy on the true bin plus the L1 of the *wrapped* yaw difference through the true bin's
residual, so the error wraps at +-pi. With ``yaw_bins = 0`` the yaw is a residual of the input,
``a = a_in + atan2(v, 1 + u)`` (or ``atan2(v, u)`` when not residual).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from inc3d.nn.features import BOX_CODE_DIM, NodeFeaturizer
from inc3d.nn.relation_pool import POOL_DIM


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
        yaw_bins: K yaw bins (0: continuous yaw, see the module docstring).
        centre_step: metres per unit of centre correction (residual mode).
        size_step: log-size per unit of size correction (residual mode).
        relation_pool: the last :data:`POOL_DIM` channels of ``h`` are the pooled input-box
            differences r of :class:`inc3d.nn.relation_pool.RelationPool`; their size part is
            added to the log-size directly, and a learned linear map of r (zero at the start) to
            the centre/size corrections.

    Shapes:
        h: (n, H), cls_emb: (n, class_dim), eg: (n, H), boxes_in: (n, 7) -> boxes: (n, 7) and a
        dict with ``yaw_logits`` (n, K) and ``yaw_res`` (n, K) when K > 0.
    """

    def __init__(self, hidden_dim: int, class_dim: int, residual: bool = True, yaw_bins: int = 24,
                 centre_step: float = 0.1, size_step: float = 0.1, relation_pool: bool = False):
        super().__init__()
        self.residual, self.yaw_bins, self.relation_pool = residual, int(yaw_bins), bool(relation_pool)
        self.centre_step, self.size_step = float(centre_step), float(size_step)
        width_in = 2 * hidden_dim + class_dim + BOX_CODE_DIM
        # two sub-heads: centre/size corrections and yaw, so that the yaw classification does
        # not dominate the hidden layers that the (small) centre/size corrections need
        self.net = _head([width_in, hidden_dim, hidden_dim, 6])
        # a node-local path (class + own box only) added to the graph path: it learns the
        # per-object priors (height on the floor, class sizes) quickly, without the variance
        # that the 2H graph inputs add to the gradient
        self.local_net = _head([class_dim + BOX_CODE_DIM, hidden_dim, hidden_dim, 6])
        self.yaw_net = _head([width_in, hidden_dim, hidden_dim, 2 * self.yaw_bins if self.yaw_bins else 2])
        self.pool_net = nn.Linear(POOL_DIM, 6) if self.relation_pool else None
        if self.yaw_bins:
            width = 2 * math.pi / self.yaw_bins
            self.register_buffer("bin_centres", torch.arange(self.yaw_bins, dtype=torch.float32) * width)
            self.bin_width = width
        self.reset_parameters()

    def yaw_from_bins(self, logits: torch.Tensor, res: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
        """(n,) yaw of the given (n,) bins."""
        r = res.gather(1, bins[:, None])[:, 0]
        return self.bin_centres[bins] + 0.5 * self.bin_width * torch.tanh(r)

    def bin_of(self, yaw: torch.Tensor) -> torch.Tensor:
        """(n,) index of the bin whose centre is nearest to each yaw."""
        return torch.remainder(torch.round(yaw / self.bin_width), self.yaw_bins).long()

    def reset_parameters(self):
        for m in list(self.net) + list(self.local_net) + list(self.yaw_net):
            if isinstance(m, nn.Linear):
                m.reset_parameters()
        with torch.no_grad():
            self.net[-1].bias.zero_()
            self.local_net[-1].bias.zero_()
            self.yaw_net[-1].bias.zero_()
            if self.pool_net is not None:
                self.pool_net.weight.zero_()
                self.pool_net.bias.zero_()
            if self.residual:
                self.net[-1].weight.zero_()
                self.local_net[-1].weight.zero_()
                if not self.yaw_bins:
                    self.yaw_net[-1].weight.zero_()
            elif not self.yaw_bins:
                self.yaw_net[-1].bias[0] = 1.0

    def forward(self, feat: NodeFeaturizer, h: torch.Tensor, cls_emb: torch.Tensor, eg: torch.Tensor,
                boxes_in: torch.Tensor) -> tuple[torch.Tensor, dict]:
        code = feat.box_code(boxes_in)
        x = torch.cat([h, cls_emb, eg, code], dim=1)
        d6 = self.net(x) + self.local_net(torch.cat([cls_emb, code], dim=1))
        if self.pool_net is not None:
            r = h[:, -POOL_DIM:]
            # r[:, 3:6] is a log-size difference in units of log_size_std
            direct = r[:, 3:6] * (feat.log_size_std / self.size_step if self.residual else 1.0)
            d6 = d6 + self.pool_net(r) + torch.cat([torch.zeros_like(direct), direct], dim=1)
        d = torch.cat([d6, self.yaw_net(x)], dim=1)
        aux: dict = {}
        if self.residual:
            centre = boxes_in[:, :3] + d[:, :3] * self.centre_step
            size = boxes_in[:, 3:6] * torch.exp(d[:, 3:6] * self.size_step)
        else:
            centre = feat.centre_mean + d[:, :3] * feat.centre_std
            size = torch.exp(feat.log_size_mean + d[:, 3:6] * feat.log_size_std)
        if self.yaw_bins:
            logits, res = d[:, 6:6 + self.yaw_bins], d[:, 6 + self.yaw_bins:]
            yaw = self.yaw_from_bins(logits, res, logits.argmax(dim=1))
            aux = {"yaw_logits": logits, "yaw_res": res}
        elif self.residual:
            yaw = boxes_in[:, 6] + torch.atan2(d[:, 7], 1.0 + d[:, 6])
        else:
            yaw = torch.atan2(d[:, 7], d[:, 6])
        return torch.cat([centre, size, yaw[:, None]], dim=1), aux

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(residual={self.residual}, yaw_bins={self.yaw_bins})"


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
        self.local_net = _head([class_dim + BOX_CODE_DIM + feature_dim, hidden_dim, hidden_dim, feature_dim])
        self.reset_parameters()

    def reset_parameters(self):
        for m in list(self.net) + list(self.local_net):
            if isinstance(m, nn.Linear):
                m.reset_parameters()
        with torch.no_grad():
            for last in (self.net[-1], self.local_net[-1]):
                last.bias.zero_()
                if self.residual:
                    last.weight.zero_()

    def forward(self, feat: NodeFeaturizer, h: torch.Tensor, cls_emb: torch.Tensor, eg: torch.Tensor,
                boxes: torch.Tensor, features_in: torch.Tensor) -> torch.Tensor:
        f_code = feat.feature_code(features_in)
        # the layout conditions the shape, but the shape loss does not move the layout
        code = feat.box_code(boxes.detach())
        d = self.net(torch.cat([h, cls_emb, eg, code, f_code], dim=1)) + \
            self.local_net(torch.cat([cls_emb, code, f_code], dim=1))
        base = f_code if self.residual else torch.zeros_like(f_code)
        return feat.feature_mean + (base + d) * feat.feature_std

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(residual={self.residual})"
