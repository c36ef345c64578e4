"""The generator interface shared by every method, and the registry that names them.

A generator is stateful: ``reset(scene_id)`` starts a session, each ``apply(update)`` consumes one
:class:`inc3d.graph.IncrementalUpdate` and returns the objects it placed or re-placed, and
``scene()`` returns everything placed so far (id -> :class:`inc3d.graph.PlacedObject`).
"""

from __future__ import annotations

import abc
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from inc3d.graph import IncrementalUpdate, PlacedObject


class Generator(abc.ABC):
    """A method that turns a stream of incremental scene-graph updates into placed 3D objects.

    This is the one contract every method meets, built-in or plug-in (docs/methods.md):

    - ``reset(scene_id)`` forgets everything; the evaluator calls it before each session (and
      after one untimed warm-up ``apply`` of the session's first update).
    - ``apply(update)`` receives one :class:`inc3d.graph.IncrementalUpdate` as the operator
      received it, in arrival order: ``new_objects`` (:class:`inc3d.graph.SceneObject`: scene-unique
      ``id``, fine SG-FRONT ``cls``, the robot's estimated :class:`inc3d.graph.Box`, optional
      ``shape_feature`` (D,) float32 and ``asset_id``) and ``new_relations``
      (:class:`inc3d.graph.Relation`, predicate 0-based in :data:`inc3d.vocab.PREDICATES`; one end
      may be an object of an earlier update). Objects of updates lost on the link never arrive.
      It returns the :class:`inc3d.graph.PlacedObject` s it placed or re-placed now (an empty list
      is fine); each has the update's object ``id``, a ``cls``, a ``box`` and an ``asset_id`` of the
      evaluator's :class:`inc3d.assets.AssetDatabase` (or None: a unit box is scored), and the
      ``transform`` (4, 4) that maps the asset's unit-box mesh into the world (default: the box's).
      It is timed: the wall time of ``apply`` plus placing the returned meshes is the update's
      ``compute_ns``; the evaluator calls it only for updates with new objects or relations.
    - ``scene()`` returns every object placed so far, ``{id: PlacedObject}``; after the last
      update it is the reconstruction that the per-object accuracy is computed on.

    Frame and units: ROS REP-103 (x forward, y left, z up; floor z = 0), metres, yaw in radians
    about +z, a box is its centre and full size along the object's own x/y/z. ``apply`` must not
    modify the update it receives.
    """

    #: registry name of the method
    name: str = "generator"

    @abc.abstractmethod
    def reset(self, scene_id: str | None = None) -> None:
        """Forget everything; the next update starts a new scene."""

    @abc.abstractmethod
    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        """Consume one update; return the objects placed or re-placed by it."""

    def scene(self) -> dict[int, PlacedObject]:
        """All objects placed so far, by id (kept in ``self._placed``, which ``reset`` clears)."""
        return dict(self._placed)

    def _keep(self, placed: list[PlacedObject]) -> list[PlacedObject]:
        """Record objects placed by the current update in the scene, and return them."""
        for p in placed:
            self._placed[p.id] = p
        return placed


@dataclass(frozen=True)
class MethodSpec:
    """How a method is built and trained.

    Attributes:
        name: registry name.
        description: one line for help texts.
        factory: ``factory(checkpoint_dir, category, assets, vocab) -> Generator``; a trainable
            method's factory also takes ``perception`` (the robot its checkpoint must be trained for).
        trainable: whether it is made from a checkpoint ``{name}-{category}.pt``.
        context: the network's global context (``inc3d.nn.CONTEXTS``), for trainable methods.
        regime: ``"incremental"`` (step by step, loss on new nodes) or ``"full"`` (whole graphs,
            loss on all nodes), for trainable methods.
        curriculum: train with the step-count curriculum (else step counts random per batch).
    """

    name: str
    description: str
    factory: Callable
    trainable: bool = True
    context: str = "cls"
    regime: str = "incremental"
    curriculum: bool = True


METHODS: dict[str, MethodSpec] = {}


def register_method(spec: MethodSpec) -> MethodSpec:
    if spec.name in METHODS:
        raise ValueError(f"method {spec.name!r} is already registered")
    METHODS[spec.name] = spec
    return spec


def method_spec(name: str) -> MethodSpec:
    """The spec of a registered method; a bad name lists the choices."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; expected one of: {', '.join(METHODS)}") from None


def checkpoint_path(checkpoint_dir: str | os.PathLike, method: str, category: str) -> Path:
    """``{checkpoint_dir}/{method}-{category}.pt``."""
    return Path(checkpoint_dir) / f"{method}-{category}.pt"


def make_method(name: str, checkpoint_dir: str | os.PathLike = "checkpoints", category: str = "all",
                assets=None, vocab=None, perception: str | None = None) -> Generator:
    """Build a registered method.

    Args:
        name: one of :data:`METHODS`.
        checkpoint_dir: where trained methods find ``{name}-{category}.pt``.
        category: room category of the checkpoint (``bedroom``, ``livingroom``, ``diningroom``, ``all``).
        assets: :class:`inc3d.assets.AssetDatabase` used for retrieval (None: no asset ids).
        vocab: expected :class:`inc3d.vocab.Vocabulary` (default: the SG-FRONT one); a checkpoint
            trained with another fails to load.
        perception: the robot the session comes from (``"oracle"`` or ``"rendered"``); a trained
            method's checkpoint trained for the other one is refused
            (:func:`inc3d.train.checkpoint.check_perception`). None: not checked. Ignored by an
            untrained method.
    """
    spec = method_spec(name)
    kwargs = dict(checkpoint_dir=checkpoint_dir, category=category, assets=assets, vocab=vocab)
    if perception is not None and spec.trainable:
        kwargs["perception"] = perception
    return spec.factory(**kwargs)
