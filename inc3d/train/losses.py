"""Training losses on new nodes: L = lambda_layout * L_layout + lambda_shape * L_shape.

- L_layout = L1(centre) + L1(size) + L1(wrap(yaw_pred - yaw_true)); centres and sizes in metres,
  yaw in radians; each L1 is a mean over nodes and components. The yaw difference is wrapped to
  [-pi, pi), so predicting 179 deg for -179 deg costs 2 deg, not 358. With yaw bins (the default
  model) the yaw term is the bin cross-entropy plus that wrapped L1 through the true bin.
- L_shape = L1(shape feature) (mean over nodes and dimensions; ground-truth rows that are NaN,
  i.e. objects without a feature, are ignored).

Defaults lambda_layout = 5, lambda_shape = 1, as in the paper (L1 terms).

Added by default (``retrieval = 0.2``; 0 gives the paper's loss): ``+ retrieval * L_retr``, the
cross-entropy of the ground-truth asset among the assets of the object's class with logits
``-||f_pred - f_asset||^2 / tau`` (:mod:`inc3d.train.retrieval`). It is computed by the trainer, which has the asset database.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from inc3d.nn.features import wrap_tensor


@dataclass
class LossWeights:
    """Weights of the loss terms."""

    layout: float = 5.0  # lambda_1
    shape: float = 1.0  # lambda_2
    yaw_ce: float = 0.1  # weight of the yaw-bin cross-entropy inside L_layout (yaw bins only)
    retrieval: float = 0.2  # weight of the retrieval cross-entropy (0: the paper's loss); docs/model.md
    retrieval_tau: float = 0.1  # its temperature, squared shape-feature units

    def __post_init__(self):
        if self.layout < 0 or self.shape < 0 or self.yaw_ce < 0 or self.retrieval < 0:
            raise ValueError(f"loss weights must be >= 0, got layout={self.layout}, shape={self.shape}, "
                             f"yaw_ce={self.yaw_ce}, retrieval={self.retrieval}")
        if not self.retrieval_tau > 0:
            raise ValueError(f"retrieval_tau must be > 0, got {self.retrieval_tau}")

    def to_dict(self) -> dict:
        return asdict(self)


def _check(pred: torch.Tensor, target: torch.Tensor, width: int | None, what: str):
    if pred.shape != target.shape or pred.dim() != 2 or (width is not None and pred.shape[1] != width):
        want = f"(n, {width})" if width is not None else "(n, D)"
        raise ValueError(f"{what}: prediction and target must both have shape {want}, got "
                         f"{tuple(pred.shape)} and {tuple(target.shape)}")


def layout_loss(pred: torch.Tensor, target: torch.Tensor, yaw_term: torch.Tensor | None = None) -> torch.Tensor:
    """L1 layout loss of (n, 7) boxes ``cx, cy, cz, sx, sy, sz, yaw``.

    ``yaw_term`` replaces the yaw L1 (used with yaw bins, see :func:`binned_yaw_loss`).
    """
    _check(pred, target, 7, "layout_loss")
    centre = (pred[:, :3] - target[:, :3]).abs().mean()
    size = (pred[:, 3:6] - target[:, 3:6]).abs().mean()
    yaw = wrap_tensor(pred[:, 6] - target[:, 6]).abs().mean() if yaw_term is None else yaw_term
    return centre + size + yaw


def binned_yaw_loss(box_decoder, aux: dict, true_yaw: torch.Tensor, ce_weight: float = 0.1) -> torch.Tensor:
    """Yaw term with bins: ``ce_weight`` x cross-entropy on the true bin + L1 of the wrapped yaw
    through that bin.

    Args:
        box_decoder: the :class:`inc3d.nn.BoxDecoder` (bin centres and widths).
        aux: its ``yaw_logits`` (n, K) and ``yaw_res`` (n, K).
        true_yaw: (n,) radians.
        ce_weight: weight of the cross-entropy (nats) against the L1 (radians).
    """
    bins = box_decoder.bin_of(true_yaw)
    ce = torch.nn.functional.cross_entropy(aux["yaw_logits"], bins)
    yaw = box_decoder.yaw_from_bins(aux["yaw_logits"], aux["yaw_res"], bins)
    return ce_weight * ce + wrap_tensor(yaw - true_yaw).abs().mean()


def shape_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """L1 shape-feature loss of (n, D) features; NaN target rows are ignored."""
    _check(pred, target, None, "shape_loss")
    valid = ~torch.isnan(target).any(dim=1)
    if not bool(valid.any()):
        return pred.sum() * 0.0
    return (pred[valid] - target[valid]).abs().mean()


def total_loss(pred_boxes: torch.Tensor, pred_feats: torch.Tensor, true_boxes: torch.Tensor,
               true_feats: torch.Tensor, weights: LossWeights | None = None,
               yaw_term: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
    """Weighted loss and its parts (floats) on the new nodes of one step."""
    w = weights or LossWeights()
    lay = layout_loss(pred_boxes, true_boxes, yaw_term)
    shp = shape_loss(pred_feats, true_feats)
    loss = w.layout * lay + w.shape * shp
    return loss, {"layout": float(lay.detach()), "shape": float(shp.detach())}


def box_errors(pred: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
    """Per-node errors of (n, 7) boxes: position and size L2 (cm), absolute yaw (deg)."""
    return {
        "pos_cm": 100.0 * torch.linalg.norm(pred[:, :3] - target[:, :3], dim=1),
        "size_cm": 100.0 * torch.linalg.norm(pred[:, 3:6] - target[:, 3:6], dim=1),
        "ang_deg": torch.rad2deg(wrap_tensor(pred[:, 6] - target[:, 6]).abs()),
    }
