"""Progress bars a user can read: a sane ETA after a slow first step, spinners where there is no
total (the graph stages' totals: tests/graph/test_graph_progress.py)."""

from __future__ import annotations

import io
import re

import pytest

from slamnav.progress import SPINNER_FRAMES, TqdmProgress


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def _eta_s(line: str) -> float:
    """The ETA of a tqdm line ``... [00:01<00:09, ...]`` in seconds."""
    m = re.search(r"<(?:(\d+):)?(\d+):(\d+)", line)
    assert m, line
    h, mi, s = (int(x) if x else 0 for x in m.groups())
    return 3600 * h + 60 * mi + s


@pytest.mark.parametrize("ours", [True, False])
def test_eta_is_not_poisoned_by_a_slow_first_step(monkeypatch, ours):
    """46 s before the first report (a numba compile), then 100 samples in the next second: the
    remaining 9,860 samples take ~70-100 s at that pace; a bar whose clock started at creation
    (plain tqdm, the control) says hours."""
    clock = FakeClock()
    monkeypatch.setattr("tqdm.std.time", clock)
    buf = io.StringIO()
    if ours:
        cm = TqdmProgress(file=buf).task("ekf forward", total=10_000, unit="sample")
    else:
        from tqdm import tqdm
        cm = tqdm(total=10_000, file=buf, mininterval=0.5)
    with cm as task:
        step = task.advance if ours else task.update
        clock.now += 46.0
        step(40)
        clock.now += 1.0
        step(100)
        line = buf.getvalue().split("\r")[-1]  # what the user sees after the first second
    eta = _eta_s(line)
    if ours:
        assert 60.0 < eta < 120.0, line
    else:
        assert eta > 600.0, line


def test_spinner_without_total_then_a_bar():
    buf = io.StringIO()
    with TqdmProgress(file=buf).task("graph: marginals", total=None, unit="kf") as task:
        for _ in range(3):
            task.spin()
        out = buf.getvalue()
        assert "0.00kf" not in out and "?kf/s" not in out
        frames = re.findall(r"graph: marginals: (\S) \[\d\d:\d\d\]", out)
        assert len(set(frames)) >= 3 and set(frames) <= set(SPINNER_FRAMES)
        task.set_total(4)  # the total is known: a bar with it
        assert "0.00/4.00" in buf.getvalue().split("\r")[-1]
        n = len(buf.getvalue())
        task.spin()  # a bar no longer spins
        assert len(buf.getvalue()) == n


def test_a_disabled_bar_draws_nothing_and_takes_every_call():
    """``slamnav -q``: the tasks are null tasks (no tqdm is built), every call still works."""
    buf = io.StringIO()
    for total in (10, None):
        with TqdmProgress(disable=True, file=buf).task("ekf forward", total=total) as task:
            task.advance(3)
            task.set_postfix("x")
            task.set_total(20)
    assert buf.getvalue() == ""
