"""The graph stages report real totals and reach them (preintegration, Levenberg-Marquardt
iterations, marginal covariances)."""

from __future__ import annotations

from contextlib import contextmanager

from graph_simkit import simulate

from slamnav.config import default_config
from slamnav.graph.estimator import make_estimator
from slamnav.progress import Progress, ProgressTask


class Recorder(Progress):
    """Records each task's total (the last one set) and how far it advanced."""

    def __init__(self):
        self.tasks: dict[str, dict] = {}

    @contextmanager
    def task(self, description, total=None, unit="it"):
        rec = self.tasks.setdefault(description, {"total": total, "done": 0.0})

        class T(ProgressTask):
            def advance(self, n=1):
                rec["done"] += n

            def set_total(self, t):
                rec["total"] = t
        yield T()


def test_graph_stages_have_totals_they_reach():
    log = simulate(duration=30.0)
    cfg = default_config()
    rec = Recorder()
    res = make_estimator("batch").run(log, cfg, rec)
    pre = rec.tasks["graph: preintegrate"]
    intervals = res.diagnostics.counters["keyframes"] - 1  # one preintegration per interval
    # one pass, or two when the heading is re-initialised from the GNSS track
    assert pre["total"] == pre["done"] and pre["total"] in (intervals, 2 * intervals)
    lm = rec.tasks["graph: Levenberg-Marquardt"]
    assert lm["total"] == cfg.graph.lm_max_iterations
    assert lm["done"] == res.diagnostics.counters["lm_iterations"] > 0
    marg = rec.tasks["graph: marginals"]
    assert marg["total"] == marg["done"] == len(res.trajectory.cov_t) > 0
