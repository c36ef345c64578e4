"""Checkpoints: tensors plus plain-data config and vocabulary, loadable with ``weights_only=True``.

A checkpoint is one ``torch.save`` of a dict::

    {"format": "inc3d-checkpoint", "version": 1,
     "method": str, "category": str,
     "model_config": dict (inc3d.nn.ModelConfig), "feature_dim": int,
     "vocabulary": {"classes": [...], "predicates": [...]},
     "norm_stats": dict (inc3d.nn.NormStats), "train_config": dict, "history": [dict, ...],
     "state_dict": {name: tensor}}

Only tensors, strings, numbers, lists and dicts: ``torch.load(path, weights_only=True)`` reads it
without executing code. Loading against another vocabulary fails with
:meth:`inc3d.vocab.Vocabulary.check_compatible`'s message. A caller that loads a checkpoint *as* a
method and category (``load_checkpoint(path, method=..., category=...)``, as
:func:`inc3d.methods.incremental3d.load_generator` does) gets :class:`CheckpointError` naming both
pairs when the stored ``method`` / ``category`` differ (a renamed or copied file); the
all-categories model is loaded as category ``"all"``.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.vocab import DEFAULT_VOCABULARY, Vocabulary

FORMAT_NAME = "inc3d-checkpoint"
FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that is missing, of another format or version, or inconsistent."""


def _plain(v):
    """Recursively convert to JSON-like plain data (weights_only-safe)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    if hasattr(v, "item"):
        return v.item()
    return str(v)


def save_checkpoint(path: str | os.PathLike, net: SceneGraphNet, method: str, category: str,
                    norm_stats: NormStats, train_config: dict | None = None,
                    history: list[dict] | None = None) -> Path:
    """Write ``net`` and its metadata to ``path`` (atomically)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "method": method,
        "category": category,
        "model_config": net.config.to_dict(),
        "feature_dim": int(net.feature_dim),
        "vocabulary": net.vocab.to_dict(),
        "norm_stats": norm_stats.to_dict(),
        "train_config": _plain(train_config or {}),
        "history": _plain(history or []),
        "state_dict": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike, vocab: Vocabulary | None = None,
                    feature_dim: int | None = None, method: str | None = None,
                    category: str | None = None) -> tuple[SceneGraphNet, dict]:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: the ``.pt`` file.
        vocab: the vocabulary the caller uses (default: SG-FRONT); must equal the checkpoint's.
        feature_dim: the asset database's shape-feature length, checked when given.
        method: the method name it is loaded under; must equal the stored ``method`` when given.
        category: the room category it is loaded under (``"all"`` for ``{method}-all.pt``); must
            equal the stored ``category`` when given.

    Returns:
        (the network in eval mode, the metadata dict without ``state_dict``).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle errors of a foreign or corrupt file
        raise CheckpointError(f"{path} is not a readable inc3d checkpoint: {exc}") from exc
    if not isinstance(blob, dict) or blob.get("format") != FORMAT_NAME:
        got = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise CheckpointError(f"{path}: expected format {FORMAT_NAME!r}, got {got!r}")
    if blob.get("version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint version {blob.get('version')} is not supported "
                              f"(this build reads version {FORMAT_VERSION})")
    stored = (blob.get("method"), blob.get("category"))
    if (method is not None and stored[0] != method) or (category is not None and stored[1] != category):
        raise CheckpointError(
            f"{path}: checkpoint of method {stored[0]!r}, category {stored[1]!r}, but it is loaded as method "
            f"{method if method is not None else stored[0]!r}, category "
            f"{category if category is not None else stored[1]!r}; use the checkpoint trained for that "
            f"method and category")
    trained_vocab = Vocabulary.from_dict(blob["vocabulary"])
    (vocab or DEFAULT_VOCABULARY).check_compatible(trained_vocab, what=f"checkpoint {path.name}")
    if feature_dim is not None and int(blob["feature_dim"]) != int(feature_dim):
        raise CheckpointError(f"{path}: trained with shape features of length {blob['feature_dim']}, "
                              f"but the asset database has length {feature_dim}")
    stats = NormStats.from_dict(blob["norm_stats"])
    net = SceneGraphNet(ModelConfig(**blob["model_config"]), trained_vocab, int(blob["feature_dim"]), stats)
    net.load_state_dict(blob["state_dict"])
    net.eval()
    meta = {k: v for k, v in blob.items() if k != "state_dict"}
    return net, meta
