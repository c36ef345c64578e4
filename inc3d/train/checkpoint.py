"""Checkpoints: tensors plus plain-data config and vocabulary, loadable with ``weights_only=True``.

A checkpoint is one ``torch.save`` of a dict::

    {"format": "inc3d-checkpoint", "version": 1,
     "method": str, "category": str,
     "model_config": dict (inc3d.nn.ModelConfig), "feature_dim": int,
     "vocabulary": {"classes": [...], "predicates": [...]},
     "norm_stats": dict (inc3d.nn.NormStats), "train_config": dict, "history": [dict, ...],
     "perception": "oracle" | "rendered",
     "state_dict": {name: tensor}}

Only tensors, strings, numbers, lists and dicts: ``torch.load(path, weights_only=True)`` reads it
without executing code. Loading against another vocabulary fails with
:meth:`inc3d.vocab.Vocabulary.check_compatible`'s message. A caller that loads a checkpoint *as* a
method and category (``load_checkpoint(path, method=..., category=...)``, as
:func:`inc3d.methods.incremental3d.load_generator` does) gets :class:`CheckpointError` naming both
pairs when the stored ``method`` / ``category`` differ (a renamed or copied file); the
all-categories model is loaded as category ``"all"``.

Which robot a checkpoint was trained for: ``perception`` (:data:`PERCEPTION_MODES`), ``"oracle"``
for training on augmented ground truth (what the oracle robot sends: true boxes plus Gaussian
noise) and ``"rendered"`` for training on sessions perceived by the rendered robot (Algorithm 2).
:func:`checkpoint_perception` reads it: the top-level key, else ``train_config["perception"]``
(a trainer that put it into the config it saves), else ``"oracle"``: a checkpoint written before
the key existed is a legacy oracle checkpoint (every one of them was trained on augmented truth).
A caller that loads a checkpoint *for* a perception mode (``load_checkpoint(path,
perception="rendered")``) gets :class:`CheckpointError` naming both modes when they differ.
:func:`set_checkpoint_perception` stamps an existing file without touching its tensors.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.vocab import DEFAULT_VOCABULARY, Vocabulary

FORMAT_NAME = "inc3d-checkpoint"
FORMAT_VERSION = 1

#: What a checkpoint can have been trained for (the robot whose input it learned from).
PERCEPTION_MODES = ("oracle", "rendered")
#: The perception of a checkpoint without the key (written before it existed).
LEGACY_PERCEPTION = "oracle"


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
                    history: list[dict] | None = None, perception: str | None = None) -> Path:
    """Write ``net`` and its metadata to ``path`` (atomically).

    ``perception``: the robot the model was trained for (:data:`PERCEPTION_MODES`); None takes
    ``train_config["perception"]`` when present, else writes no key (read as ``"oracle"``).
    """
    path = Path(path)
    if perception is None and isinstance(train_config, dict) and train_config.get("perception") is not None:
        perception = train_config["perception"]
    if perception is not None:
        _check_mode(perception, f"save_checkpoint({path.name!r}) perception")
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
        **({"perception": str(perception)} if perception is not None else {}),
        "state_dict": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)
    return path


def _check_mode(value, what: str) -> str:
    if value not in PERCEPTION_MODES:
        raise CheckpointError(f"{what}: expected one of {', '.join(map(repr, PERCEPTION_MODES))}, got {value!r}")
    return value


def _stored_perception(meta: dict):
    """The ``perception`` a checkpoint's metadata holds (top level, else its train_config), or None."""
    value = meta.get("perception")
    if value is None and isinstance(meta.get("train_config"), dict):
        value = meta["train_config"].get("perception")
    return value


def checkpoint_perception(meta: dict, path: str | os.PathLike | None = None) -> str:
    """The perception mode a checkpoint was trained for, from its metadata (module docstring).

    Raises:
        CheckpointError: the stored value is none of :data:`PERCEPTION_MODES`.
    """
    value = _stored_perception(meta)
    if value is None:
        return LEGACY_PERCEPTION
    return _check_mode(value, f"{path if path is not None else 'checkpoint'}: metadata 'perception'")


def check_perception(meta: dict, perception: str | None, path: str | os.PathLike) -> str:
    """The checkpoint's perception mode; :class:`CheckpointError` naming both when ``perception``
    (the mode it is loaded for; None: any) differs."""
    stored = checkpoint_perception(meta, path)
    if perception is not None and stored != _check_mode(perception, f"{path}: expected perception"):
        legacy = " (no 'perception' in its metadata: a legacy oracle checkpoint)" \
            if _stored_perception(meta) is None else ""
        raise CheckpointError(f"{path}: checkpoint trained for the {stored} robot{legacy}, but it is loaded for "
                              f"{perception} perception; use a checkpoint trained for {perception} perception")
    return stored


_META: dict[tuple, dict] = {}


def read_checkpoint_meta(path: str | os.PathLike) -> dict:
    """A checkpoint's metadata (everything but ``state_dict``) without building its network; read
    once per process per (path, modification time, size).

    Raises:
        CheckpointError: no file, or not a readable checkpoint of this format.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _META:
        if len(_META) >= 256:
            _META.clear()
        blob = _read_blob(path)
        _META[key] = {k: v for k, v in blob.items() if k != "state_dict"}
    return dict(_META[key])


def _read_blob(path: Path) -> dict:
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
    return blob


def set_checkpoint_perception(path: str | os.PathLike, perception: str) -> Path:
    """Stamp an existing checkpoint with ``perception`` (rewritten atomically; the tensors, and every
    other key, are stored unchanged)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    blob = _read_blob(path)
    blob["perception"] = _check_mode(perception, f"{path}: perception")
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike, vocab: Vocabulary | None = None,
                    feature_dim: int | None = None, method: str | None = None,
                    category: str | None = None, perception: str | None = None) -> tuple[SceneGraphNet, dict]:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: the ``.pt`` file.
        vocab: the vocabulary the caller uses (default: SG-FRONT); must equal the checkpoint's.
        feature_dim: the asset database's shape-feature length, checked when given.
        method: the method name it is loaded under; must equal the stored ``method`` when given.
        category: the room category it is loaded under (``"all"`` for ``{method}-all.pt``); must
            equal the stored ``category`` when given.
        perception: the robot it is loaded for (:data:`PERCEPTION_MODES`); must equal
            :func:`checkpoint_perception` of the file when given.

    Returns:
        (the network in eval mode, the metadata dict without ``state_dict``).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    blob = _read_blob(path)
    stored = (blob.get("method"), blob.get("category"))
    if (method is not None and stored[0] != method) or (category is not None and stored[1] != category):
        raise CheckpointError(
            f"{path}: checkpoint of method {stored[0]!r}, category {stored[1]!r}, but it is loaded as method "
            f"{method if method is not None else stored[0]!r}, category "
            f"{category if category is not None else stored[1]!r}; use the checkpoint trained for that "
            f"method and category")
    check_perception(blob, perception, path)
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
