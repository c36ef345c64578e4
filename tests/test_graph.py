import math

import numpy as np
import pytest

from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject, accumulate, wrap_angle
from inc3d.vocab import (DEFAULT_VOCABULARY, NUM_PREDICATES, PREDICATES, Vocabulary, VocabularyError,
                         coarse_class, predicate_index)


def test_predicates_in_sgfront_order():
    assert NUM_PREDICATES == 15
    assert PREDICATES[0] == "left" and PREDICATES[6] == "standing on" and PREDICATES[14] == "same material as"
    assert predicate_index("close by") == 4


def test_unknown_names_list_choices():
    with pytest.raises(VocabularyError, match="unknown object class 'sofa_bed'.*double_bed"):
        coarse_class("sofa_bed")
    with pytest.raises(VocabularyError, match="unknown predicate"):
        predicate_index("under")


def test_vocabulary_compatibility_message():
    other = Vocabulary(classes=DEFAULT_VOCABULARY.classes[:-1])
    with pytest.raises(ValueError, match="different class vocabulary.*missing \\['wine_cabinet'\\]"):
        DEFAULT_VOCABULARY.check_compatible(other)
    DEFAULT_VOCABULARY.check_compatible(Vocabulary.from_dict(DEFAULT_VOCABULARY.to_dict()))


def test_box_transform_maps_unit_box_to_corners():
    box = Box([1.0, 2.0, 0.5], [2.0, 1.0, 1.0], math.pi / 2)
    unit = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    mapped = unit @ box.transform()[:3, :3].T + box.transform()[:3, 3]
    np.testing.assert_allclose(mapped, box.corners(), atol=1e-12)
    # yaw 90 deg: the object's x extent (2 m) now lies along world y
    np.testing.assert_allclose(np.ptp(box.corners(), axis=0), [1.0, 2.0, 1.0], atol=1e-12)
    assert box.bottom == 0.0 and box.top == 1.0


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi, -3 * math.pi])), [0.0, 0.0, -math.pi])


def test_relation_checks():
    with pytest.raises(ValueError, match="predicate index must be in \\[0, 15\\), got 15"):
        Relation(1, 15, 2)
    with pytest.raises(ValueError, match="two distinct objects"):
        Relation(1, 0, 1)


def _scene():
    objs = [SceneObject(i, c, Box([i, 0, 0.5], [1, 1, 1], 0.0), np.ones(4) * i, f"a{i}")
            for i, c in enumerate(["double_bed", "nightstand", "lamp"])]
    return Scene("s0", "bedroom", objs, [Relation(1, 0, 0), Relation(2, 6, 1)], [0, 0, 4, 4])


def test_scene_round_trip_and_validation():
    s = _scene()
    back = Scene.from_dict(s.to_dict())
    assert back.to_dict() == s.to_dict()
    with pytest.raises(ValueError, match="unknown object"):
        Scene("bad", "bedroom", s.objects, [Relation(0, 0, 9)])


def test_accumulate_updates():
    s = _scene()
    u0 = IncrementalUpdate("s0", 0, s.objects[:2], [s.relations[0]])
    u1 = IncrementalUpdate("s0", 1, s.objects[2:], [s.relations[1]])
    assert IncrementalUpdate.from_dict(u1.to_dict()).to_dict() == u1.to_dict()
    states = list(accumulate([u0, u1]))
    assert [len(o) for o, _ in states] == [2, 3] and [len(r) for _, r in states] == [1, 2]
