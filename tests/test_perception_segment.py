"""Segmentation and the confusion model."""

import numpy as np

from teleop_sim.perception.segment import (CONFUSION_GROUPS, ConfusionModel, confusion_probability, group_of,
                                           segment_instances)


def test_instances_drop_small_ones_and_invalid_depth():
    inst = np.full((4, 6), -1, np.int32)
    inst[0, :3] = 5
    inst[1, :2] = 9
    inst[2:, :] = 3
    depth = np.ones((4, 6), np.float32)
    depth[2, 0] = np.nan
    out, dropped = segment_instances(inst, depth, 3)
    assert [i.object_id for i in out] == [3, 5] and dropped == 1
    assert out[0].pixels.tolist() == [13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23]


def test_confusion_stays_in_its_group_and_grows_as_visibility_shrinks():
    assert confusion_probability(0.0, 0.05, 0.6, 0.4) == 0.6
    assert confusion_probability(0.4, 0.05, 0.6, 0.4) == 0.05
    assert confusion_probability(0.9, 0.05, 0.6, 0.4) == 0.05
    rates = {}
    for v in (0.02, 0.2, 0.5):
        model = ConfusionModel(CONFUSION_GROUPS, 0.05, 0.6, 0.4, np.random.default_rng(1))
        labels = [model.label(k % 20, "dining_chair", v) for k in range(4000)]
        assert set(labels) <= set(group_of("dining_chair"))
        rates[v] = np.mean([lab != "dining_chair" for lab in labels])
        # one consistent confuser per object
        per_obj = {}
        for k, lab in enumerate(labels):
            if lab != "dining_chair":
                per_obj.setdefault(k % 20, set()).add(lab)
        assert all(len(s) == 1 for s in per_obj.values())
    assert rates[0.02] > rates[0.2] > rates[0.5]
    assert abs(rates[0.5] - 0.05) < 0.015
    sofa = ConfusionModel(CONFUSION_GROUPS, 0.5, 1.0, 0.4, np.random.default_rng(0))
    assert {sofa.label(1, "sofa", 0.0) for _ in range(50)} == {"sofa"}
