"""The batch outlier removal's share rule (slamnav/graph/batch_outliers.py): isolated faults are
removed, a log whose fixes fail the residual test by the dozen is left to the robust kernel."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from slamnav.graph.batch_outliers import too_many_outliers


@dataclass(frozen=True)
class _Rec:
    k: int
    kind: str


def _records(n_pos: int) -> list[_Rec]:
    """``n_pos`` position records, each with a velocity record (which must not count)."""
    return [r for k in range(n_pos) for r in (_Rec(k, "pos"), _Rec(k, "vel"))]


@pytest.mark.parametrize("n_found, refused", [(0, False), (20, False), (25, False), (26, True),
                                              (44, True)])
def test_share_of_position_fixes(n_found, refused):
    recs = _records(500)  # 5 % of 500 = 25 fixes
    w = too_many_outliers(set(range(n_found)), recs)
    assert (w is not None) == refused
    if refused:
        assert f"{n_found} of 500 fixes" in w and "\n" not in w


def test_no_fixes_is_never_too_many():
    assert too_many_outliers(set(), []) is None
