"""The comparison tables' helpers (teleop_sim.report.comparisons) on hand-made accuracy tables."""

import pandas as pd
import pytest

from teleop_sim.report.comparisons import ordering, seed_half_ranges, seed_table, side_by_side


def _acc(rows):
    return pd.DataFrame(rows, columns=["method", "category", "E_pos cm", "E_size cm", "E_ang deg", "CD m", "F-score"])


def test_ordering_marks_differences_below_the_seed_spread_as_ties():
    main = _acc([("incremental3d", "all", 10.0, 20.0, 5.0, 0.1, 0.5), ("baseline2", "all", 10.1, 25.0, 5.0, 0.1, 0.5),
                 ("passthrough", "all", 14.0, 40.0, 9.0, 0.2, 0.3), ("baseline2", "bedroom", 1.0, 1.0, 1.0, 0.1, 0.5)])
    s0 = _acc([("incremental3d", "all", 10.0, 20.0, 5.0, 0.1, 0.5), ("baseline2", "all", 10.1, 25.0, 5.0, 0.1, 0.5)])
    s1 = _acc([("incremental3d", "all", 10.4, 21.0, 5.0, 0.1, 0.5), ("baseline2", "all", 10.0, 25.5, 5.0, 0.1, 0.5)])
    spread = seed_half_ranges(s0, s1, ("E_pos cm", "E_size cm"))
    assert spread == pytest.approx({"E_pos cm": 0.2, "E_size cm": 0.5})
    pos = ordering(main, spread, "E_pos cm")
    assert pos.index("Incremental3D") < pos.index("Baseline 2") < pos.index("Passthrough")
    assert pos.count("≈") == 1 and pos.count("<") == 1  # 10.0 vs 10.1 is within 0.2; the bedroom row is ignored
    assert ordering(main, spread, "E_size cm").count("<") == 2
    t = seed_table(s0, s1).set_index("method")
    assert t.loc["Incremental3D", "E_pos cm"] == "10.200 ± 0.200"
    both = side_by_side(s0, s1, "a", "b")
    assert list(both.columns[:4]) == ["method", "category", "E_pos cm (a)", "E_pos cm (b)"]
