"""A small fleet pushed through REAL ``dask scheduler`` / ``dask worker`` processes on loopback
(and through the embedded LocalCluster): broken inputs are reported with their reason, a worker
SIGKILLed mid-run costs nothing but a retry, a re-run skips finished flights, Ctrl-C keeps
finished results and marks the rest "not run"."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.fleet import run_batch
from slamnav.fleet.summary import read_summary_csv
from slamnav.pipeline import outputs_complete

ESTIMATOR = "ekf"
DURATION_S = 20.0
N_GOOD = 4


@pytest.fixture(scope="session")
def flights(tmp_path_factory) -> list[Path]:
    """Short simulated paper_uav flights (folders with flight.h5 and truth)."""
    from slamnav.sim import load_scenario, scenario_path, simulate, write_simulation
    root = tmp_path_factory.mktemp("flights")
    sc = load_scenario(scenario_path("paper_uav"))
    out = []
    for seed in range(N_GOOD):
        d = root / f"uav_{seed}"
        write_simulation(simulate(sc, seed=seed, duration_s=DURATION_S), d)
        out.append(d)
    return out


def _broken_inputs(root: Path, good: Path, out: Path) -> list[Path]:
    """A non-HDF5 file, a truncated log, a log the estimator refuses (no GNSS: EstimatorError),
    and a good log whose output folder is blocked by a file (an OutputError, checked before the
    log is loaded: deterministic, not retried)."""
    from slamnav.io.native import write_flightlog
    from slamnav.io.logs import load_log
    garbage = root / "garbage.h5"
    garbage.write_bytes(b"this is not an HDF5 file\n" * 10)
    truncated = root / "truncated.h5"
    truncated.write_bytes((good / "flight.h5").read_bytes()[:4096])
    nognss = write_flightlog(load_log(good).replace(gnss=None), root / "nognss.h5")
    blocked = root / "blocked"
    blocked.symlink_to(good, target_is_directory=True)
    out.mkdir()
    (out / "blocked").write_text("a file where the output folder should go")
    return [garbage, truncated, nognss, blocked]


def _failed_attempts(cluster, key_prefix: str) -> int:
    """How many executions of our task (key prefix) raised on a worker, from the scheduler's
    transition log (stimuli ``task-erred-*``: a retry or the final error)."""
    def count(dask_scheduler, prefix=key_prefix):
        return sum(1 for ev in dask_scheduler.transition_log
                   if str(ev.key).startswith(prefix) and ev.start == "processing"
                   and str(ev.stimulus_id).startswith("task-erred"))
    with cluster.client() as c:
        return c.run_on_scheduler(count)


def _released_by_worker_loss(cluster, keys) -> list:
    """Those of ``keys`` the scheduler took back from a worker because its connection died."""
    def find(dask_scheduler, keys=tuple(str(k) for k in keys)):
        return sorted({str(ev.key) for ev in dask_scheduler.transition_log
                       if str(ev.key) in keys and ev.start == "processing"
                       and str(ev.stimulus_id).startswith("handle-worker-cleanup")})
    with cluster.client() as c:
        return c.run_on_scheduler(find)


class WorkerKiller(threading.Thread):
    """SIGKILLs the first worker process seen processing one of our tasks."""

    def __init__(self, cluster):
        super().__init__(daemon=True)
        self.cluster = cluster
        self.killed: tuple[str, int, list] | None = None
        self.stop = threading.Event()

    def run(self):
        with self.cluster.client() as c:
            pids = c.run(os.getpid)
            deadline = time.monotonic() + 60
            while not self.stop.is_set() and time.monotonic() < deadline:
                for addr, keys in c.processing().items():
                    ours = [k for k in keys if str(k).startswith("slamnav-")]
                    if ours and addr in pids:
                        os.kill(pids[addr], signal.SIGKILL)
                        self.killed = (addr, pids[addr], ours)
                        return
                time.sleep(0.01)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_real_cluster_broken_inputs_and_a_killed_worker(dask_cluster, flights, tmp_path):
    out = tmp_path / "out"
    inputs = flights[:2] + _broken_inputs(tmp_path, flights[0], out) + flights[2:]
    killer = WorkerKiller(dask_cluster)
    killer.start()
    rep = run_batch(inputs, ESTIMATOR, out, default_config(), scheduler=dask_cluster.address)
    killer.stop.set()
    killer.join(10)

    assert killer.killed is not None, "no worker was seen running a flight"
    _, pid, keys = killer.killed
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)
    # the kill hit running work: the scheduler took those tasks back and ran them elsewhere
    assert _released_by_worker_loss(dask_cluster, keys)

    assert [r.flight for r in rep.rows] == ["uav_0", "uav_1", "garbage", "truncated", "nognss",
                                            "blocked", "uav_2", "uav_3"]
    good = [r for r in rep.rows if r.flight.startswith("uav_")]
    assert all(r.status == "ok" for r in good), [(r.flight, r.reason) for r in good]
    for r in good:
        d = Path(r.out_dir)
        assert d == out / r.flight and outputs_complete(d)
        assert (d / "metrics.json").is_file() and "pos_h_rmse_m" in r.metrics
        rows = (d / "trajectory.csv").read_text().splitlines()
        assert rows[0].startswith("t,lat_deg,lon_deg,h_m,v_n,v_e,v_d,roll_deg,pitch_deg,yaw_deg")
        assert len(rows) > DURATION_S * 50
    g, tr = rep.row("garbage"), rep.row("truncated")
    assert g.status == "failed" and "LogFormatError" in g.reason and "garbage.h5" in g.reason
    assert tr.status == "failed" and "truncated.h5" in tr.reason
    assert not outputs_complete(out / "garbage")
    ng = rep.row("nognss")
    assert ng.status == "failed" and ng.reason.startswith("EstimatorError: ")
    assert "GNSS" in ng.reason
    bl = rep.row("blocked")
    assert bl.status == "failed" and bl.reason.startswith("OutputError")
    assert "exists and is not a folder" in bl.reason
    # deterministic SlamnavErrors come back as results (never raised, never retried)
    assert _failed_attempts(dask_cluster, "slamnav-garbage-") == 0
    assert _failed_attempts(dask_cluster, "slamnav-nognss-") == 0
    assert _failed_attempts(dask_cluster, "slamnav-blocked-") == 0
    assert rep.n_failed == 4 and rep.n_ok == N_GOOD and not rep.interrupted

    csv_rows = read_summary_csv(out / "summary.csv")
    assert [(c["flight"], c["status"]) for c in csv_rows] == [(r.flight, r.status)
                                                               for r in rep.rows]
    assert csv_rows[2]["reason"] == g.reason and csv_rows[2]["status"] == "failed"
    assert float(csv_rows[0]["pos_h_rmse_m"]) == pytest.approx(good[0].metrics["pos_h_rmse_m"])
    assert "8 flights: 4 ok (0 already complete), 4 failed, 0 not run" in rep.table_text

    # a re-run recomputes nothing that is complete
    stamps = {r.flight: (out / r.flight / "run.json").stat().st_mtime_ns for r in good}
    rep2 = run_batch(inputs, ESTIMATOR, out, default_config(), scheduler=dask_cluster.address)
    for r in rep2.rows:
        if r.flight.startswith("uav_"):
            assert r.status == "ok" and r.skipped
            assert (out / r.flight / "run.json").stat().st_mtime_ns == stamps[r.flight]
            before = rep.row(r.flight).metrics["pos_h_rmse_m"]
            assert r.metrics["pos_h_rmse_m"] == pytest.approx(before)
        else:
            assert r.status == "failed" and not r.skipped
    assert rep2.n_skipped == N_GOOD


def test_ctrl_c_keeps_finished_flights_and_marks_the_rest_not_run(dask_cluster, flights,
                                                                 tmp_path):
    """Ctrl-C (SIGINT to the client) once the first flight is written. 24 flights (names
    uav_0 .. uav_3, uav_0-2 ... uav_3-6), so that many are still unfinished when it comes."""
    inputs = flights * 6
    out = tmp_path / "out"

    def interrupt_when_first_done():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if any(outputs_complete(d) for d in out.glob("*") if d.is_dir()):
                # a real SIGINT to the main thread, as a terminal's Ctrl-C delivers it
                signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
                return
            time.sleep(0.01)

    # a shell starting a job in the background (``cmd &``, no job control) makes it ignore
    # SIGINT, and Python then installs no KeyboardInterrupt handler: restore the terminal's
    # behaviour for the test, whatever started pytest
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    th = threading.Thread(target=interrupt_when_first_done, daemon=True)
    th.start()
    try:
        rep = run_batch(inputs, ESTIMATOR, out, default_config(), scheduler=dask_cluster.address)
    finally:
        signal.signal(signal.SIGINT, previous)
    th.join(5)
    assert rep.interrupted
    statuses = {r.flight: r.status for r in rep.rows}
    assert set(statuses.values()) <= {"ok", "not run"}
    assert 1 <= sum(s == "ok" for s in statuses.values()) < len(inputs)
    assert rep.n_not_run >= 1
    for r in rep.rows:
        if r.status == "ok":
            assert outputs_complete(out / r.flight)
        else:
            assert "interrupted" in r.reason
    csv_rows = read_summary_csv(out / "summary.csv")
    assert {c["flight"]: c["status"] for c in csv_rows} == statuses

    # finishing the job: what was done stays, the rest runs
    rep2 = run_batch(inputs, ESTIMATOR, out, default_config(), scheduler=dask_cluster.address)
    assert rep2.n_ok == len(inputs) and not rep2.interrupted
    for r in rep2.rows:
        if statuses[r.flight] == "ok":
            assert r.skipped
    # the duplicated inputs produced identical results (same log, deterministic estimator)
    a = np.loadtxt(out / "uav_1" / "trajectory.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(out / "uav_1-2" / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(a, b)


def test_unreachable_scheduler_is_one_clear_error(tmp_path, flights, monkeypatch):
    import socket
    from slamnav.fleet import SchedulerError, cluster
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    with pytest.raises(SchedulerError, match=f"cannot reach the Dask scheduler at {addr}"):
        run_batch(flights[:1], ESTIMATOR, tmp_path / "o", default_config(), scheduler=addr)
