"""The SG-FRONT vocabulary: fine object classes, their coarse mapping, and the 15 predicates.

SG-FRONT (CommonScenes, Zhai et al. 2023) labels 3D-FRONT rooms with fine classes and 15
relationship types. ``relationships.txt`` numbers the predicates from 1; this module keeps the
same order and exposes both the 0-based index used inside the project (``PREDICATES[i]``) and the
1-based SG-FRONT id (``i + 1``) used in the JSON files.

The coarse classes are the ones used in reports and in ``../shared/REAL_STATS.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

#: The 15 SG-FRONT predicates in SG-FRONT's id order (SG-FRONT id = index + 1).
PREDICATES: tuple[str, ...] = (
    "left",
    "right",
    "front",
    "behind",
    "close by",
    "above",
    "standing on",
    "bigger than",
    "smaller than",
    "taller than",
    "shorter than",
    "symmetrical to",
    "same style as",
    "same super category as",
    "same material as",
)
NUM_PREDICATES = len(PREDICATES)
PREDICATE_INDEX: dict[str, int] = {name: i for i, name in enumerate(PREDICATES)}

#: Fine classes of SG-FRONT (all room types), mapped to the coarse class used in reports.
#: ``floor`` exists in SG-FRONT graphs as a node without a box; the project does not model it
#: as an object (see :mod:`inc3d.datasets.sgfront`).
FINE_TO_COARSE: dict[str, str] = {
    "armchair": "chair",
    "bookshelf": "bookshelf",
    "cabinet": "cabinet",
    "ceiling_lamp": "lamp",
    "chair": "chair",
    "children_cabinet": "cabinet",
    "chinese_chair": "chair",
    "coffee_table": "table",
    "console_table": "table",
    "corner_side_table": "table",
    "desk": "desk",
    "dining_chair": "chair",
    "dining_table": "table",
    "double_bed": "bed",
    "dressing_chair": "chair",
    "dressing_table": "table",
    "kids_bed": "bed",
    "lamp": "lamp",
    "lounge_chair": "chair",
    "nightstand": "nightstand",
    "pendant_lamp": "lamp",
    "round_end_table": "table",
    "shelf": "shelf",
    "single_bed": "bed",
    "sofa": "sofa",
    "stool": "chair",
    "table": "table",
    "tv_stand": "tv_stand",
    "wardrobe": "wardrobe",
    "wine_cabinet": "cabinet",
}
FINE_CLASSES: tuple[str, ...] = tuple(sorted(FINE_TO_COARSE))
COARSE_CLASSES: tuple[str, ...] = tuple(sorted(set(FINE_TO_COARSE.values())))

#: "Super categories" used by the ``same super category as`` predicate: furniture families.
COARSE_TO_SUPER: dict[str, str] = {
    "bed": "bed",
    "bookshelf": "storage",
    "cabinet": "storage",
    "chair": "seating",
    "desk": "table",
    "lamp": "lighting",
    "nightstand": "storage",
    "shelf": "storage",
    "sofa": "seating",
    "table": "table",
    "tv_stand": "storage",
    "wardrobe": "storage",
}


class VocabularyError(ValueError):
    """A class or predicate name that the vocabulary does not know."""

    def __init__(self, kind: str, name: object, choices: Sequence[str]):
        self.kind, self.name, self.choices = kind, name, tuple(choices)
        super().__init__(f"unknown {kind} {name!r}; expected one of: {', '.join(choices)}")


def coarse_class(fine: str) -> str:
    """Coarse class of a fine SG-FRONT class name; raises :class:`VocabularyError`."""
    try:
        return FINE_TO_COARSE[fine]
    except KeyError:
        raise VocabularyError("object class", fine, FINE_CLASSES) from None


def super_category(fine: str) -> str:
    """Super category (furniture family) of a fine class, for ``same super category as``."""
    return COARSE_TO_SUPER[coarse_class(fine)]


def predicate_index(name: str) -> int:
    """0-based index of a predicate name; raises :class:`VocabularyError`."""
    try:
        return PREDICATE_INDEX[name]
    except KeyError:
        raise VocabularyError("predicate", name, PREDICATES) from None


@dataclass(frozen=True)
class Vocabulary:
    """The class and predicate lists a model was trained with (stored in checkpoints).

    Attributes:
        classes: fine class names; a class's index is its position.
        predicates: predicate names; a predicate's index is its position.
    """

    classes: tuple[str, ...] = FINE_CLASSES
    predicates: tuple[str, ...] = PREDICATES
    _index: dict = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self):
        object.__setattr__(self, "_index", {c: i for i, c in enumerate(self.classes)})

    def class_index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise VocabularyError("object class", name, self.classes) from None

    @property
    def num_classes(self) -> int:
        return len(self.classes)

    @property
    def num_predicates(self) -> int:
        return len(self.predicates)

    def to_dict(self) -> dict:
        return {"classes": list(self.classes), "predicates": list(self.predicates)}

    @classmethod
    def from_dict(cls, d: dict) -> "Vocabulary":
        return cls(classes=tuple(d["classes"]), predicates=tuple(d["predicates"]))

    def check_compatible(self, other: "Vocabulary", what: str = "checkpoint") -> None:
        """Raise ValueError naming the difference when ``other`` differs from this vocabulary."""
        if self.classes != other.classes:
            missing = sorted(set(self.classes) - set(other.classes))
            extra = sorted(set(other.classes) - set(self.classes))
            raise ValueError(
                f"{what} was trained with a different class vocabulary "
                f"({len(other.classes)} classes, expected {len(self.classes)}; "
                f"missing {missing}, unexpected {extra}, or a different order)"
            )
        if self.predicates != other.predicates:
            raise ValueError(
                f"{what} was trained with different predicates: expected {list(self.predicates)}, "
                f"got {list(other.predicates)}"
            )


DEFAULT_VOCABULARY = Vocabulary()
