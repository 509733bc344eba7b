"""Real time of ``slamnav live --estimator ekf|isam2|fixed-lag`` fed by ``slamnav replay`` over
loopback UDP.

Usage::

    .venv/bin/python scripts/bench_live.py [--minutes 2] [--speeds 5,10,20,40]
        [--estimators ekf,isam2,fixed-lag]

Each step below is made for each estimator (no landmarks: a MAVLink stream has none).

1. At 1x: a simulated ``paper_uav`` flight (200 Hz IMU, 5 Hz GNSS) of ``--minutes`` replayed
   in real time; the update latency (arrival of a GNSS message -> posterior) median / p95 / max
   and the backlog (how long a sample waits before it is processed) in the first and second
   half of the run: flat = the same.
2. The highest speed kept up with: the first minute replayed at each of ``--speeds``; a speed
   is kept up with when no packet is lost and the backlog does not grow: its second-half mean
   is at most the first half's (which holds the one-off burst of the alignment) plus
   ``KEEP_UP_BACKLOG_S``.
3. The baseline, measured in the same run: the offline ``slamnav run --estimator E`` on the
   same minute (whole process, real-time factor from its run.json); the live ratio is the
   highest kept-up speed over the offline real-time factor.

Every figure is of whole processes (``python -m slamnav ...``), as a user runs them. The output:
one plain line per run (latency median / p95 / max, backlog first / second half mean and max,
packets lost, and run.json ``update_latency_stages``: queued / reorder / estimate), then the
whole result as JSON. ``--minutes 1 --speeds 1 --estimators ekf,isam2`` is the 1x check.
``--minutes`` is at most paper_uav's flight (5.7 min); a longer replay (the 30 min flat-backlog
check, docs/live.md) is run by hand on ``long_flight`` with ``slamnav live`` + ``slamnav replay``.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEEP_UP_BACKLOG_S = 0.05
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def _slamnav(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "slamnav", "-q", *args], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _manifest(folder: Path, port: int, window_s: float | None = None) -> Path:
    """A live manifest; ``window_s``: its ``reorder_window_s`` (None: the default)."""
    p = folder / f"live_{port}.toml"
    window = "" if window_s is None else f"reorder_window_s = {window_s}\n"
    p.write_text(f"""name = "bench"
[source]
url = "udp://127.0.0.1:{port}"
{window}idle_timeout_s = 2.0
start_timeout_s = 120.0
[imu]
noise = {{ preset = "tactical" }}
[gnss]
lever_arm_m = [0.4, 0.0, -0.3]
""")
    return p


def live_run(log: Path, folder: Path, speed: float, estimator: str = "ekf",
             window_s: float | None = None, tag: str = "sweep") -> dict:
    port = _port()
    # a folder of its own: the replay starts once live.csv exists (the source is open)
    out = folder / f"live_{estimator}_{speed:g}x_{log.name}_{tag}"
    if out.exists():
        raise SystemExit(f"{out} exists: each live run needs a folder of its own")
    proc = _slamnav("live", str(_manifest(folder, port, window_s)), "--estimator", estimator, "--out", str(out))
    while not (out / "live.csv").exists():
        if proc.poll() is not None:
            raise SystemExit(f"slamnav live failed: {proc.communicate()}")
        time.sleep(0.05)
    rp = _slamnav("replay", str(log), "--to", f"udp://127.0.0.1:{port}", "--speed", str(speed))
    r_out, r_err = rp.communicate()
    if rp.returncode != 0:
        proc.kill()
        raise SystemExit(f"slamnav replay {log} failed: {r_err.strip()}")
    _, err = proc.communicate(timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"slamnav live failed: {err}")
    rec = json.loads((out / "run.json").read_text())
    sent = int(r_out.split()[1])
    c = rec["stream_counters"]
    b = rec["backlog"]
    return {"speed": speed, "sent": sent, "received": c["imu_received"] + c["gnss_received"],
            "lost": sent - c["imu_received"] - c["gnss_received"],
            "update_latency": rec["update_latency"],
            "update_latency_stages": rec.get("update_latency_stages"),
            "backlog_first_half_mean_s": b["first_half_mean_s"],
            "backlog_second_half_mean_s": b["second_half_mean_s"], "backlog_max_s": b["max_s"],
            "wall_s": rec["wall_time_s"],
            "relinearizations_skipped": rec["counters"].get("relinearizations_skipped")}


def offline_rtf(log: Path, folder: Path, estimator: str = "ekf") -> float:
    out = folder / f"offline_{estimator}"
    p = _slamnav("run", str(log), "--estimator", estimator, "--out", str(out))
    p.communicate()
    return float(json.loads((out / "run.json").read_text())["realtime_factor"])


def simulate(folder: Path, seconds: float) -> Path:
    out = folder / f"sim_{seconds:g}"
    if out.exists():  # --minutes 1: the same flight as the sweep's minute
        return out
    p = _slamnav("simulate", "paper_uav", "--duration", str(seconds), "--out", str(out))
    _, err = p.communicate()
    if p.returncode != 0:  # e.g. --minutes longer than paper_uav's flight (344.7 s)
        raise SystemExit(f"slamnav simulate paper_uav --duration {seconds:g} failed: {err.strip()}")
    return out


def bench(estimator: str, hour: Path | None, minute: Path, folder: Path, speeds: list[float],
          window_s: float | None = None) -> dict:
    res = {}
    if hour is not None:
        res["realtime_1x"] = live_run(hour, folder, 1.0, estimator, window_s, tag="long")
    res["offline_realtime_factor"] = offline_rtf(minute, folder, estimator)
    res["speeds"] = [live_run(minute, folder, s, estimator, window_s) for s in speeds]
    kept = [r["speed"] for r in res["speeds"] if r["lost"] == 0
            and (r["backlog_second_half_mean_s"] or 0.0)
            <= (r["backlog_first_half_mean_s"] or 0.0) + KEEP_UP_BACKLOG_S]
    res["highest_speed_kept_up"] = max(kept) if kept else None
    if kept:
        res["live_over_offline"] = max(kept) / res["offline_realtime_factor"]
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=2.0)
    ap.add_argument("--speeds", default="5,10,20,40")
    ap.add_argument("--estimators", default="ekf,isam2,fixed-lag")
    ap.add_argument("--reorder-window", type=float, default=None,
                    help="the live manifest's reorder_window_s (default: the manifest default)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        folder = Path(td)
        long = simulate(folder, 60 * a.minutes) if a.minutes > 0 else None  # 0: sweep only
        minute = simulate(folder, 60.0)
        speeds = [float(s) for s in a.speeds.split(",")]
        res = {e: bench(e, long, minute, folder, speeds, a.reorder_window)
               for e in a.estimators.split(",")}
    sys.stdout.write(summary(res))
    json.dump(res, sys.stdout, indent=2)
    sys.stdout.write("\n")


def _ms(d: dict | None, key: str) -> str:
    return f"{1e3 * d[key]:.1f}" if d and d.get(key) is not None else "-"


def _line(estimator: str, label: str, r: dict) -> str:
    lat, st = r["update_latency"], r.get("update_latency_stages") or {}
    stages = " ".join(f"{k} {_ms(st.get(k), 'median_s')}/{_ms(st.get(k), 'p95_s')}"
                      for k in ("queued", "reorder", "estimate"))
    return (f"{estimator:9s} {label:>8s}  latency median/p95/max {_ms(lat, 'median_s')}/"
            f"{_ms(lat, 'p95_s')}/{_ms(lat, 'max_s')} ms  backlog 1st/2nd half mean "
            f"{_ms(r, 'backlog_first_half_mean_s')}/{_ms(r, 'backlog_second_half_mean_s')} ms, "
            f"max {_ms(r, 'backlog_max_s')} ms  lost {r['lost']}  [stages median/p95 ms: {stages}]\n")


def summary(res: dict) -> str:
    """The figures in plain lines (ms), before the full JSON."""
    out = []
    for e, r in res.items():
        if "realtime_1x" in r:
            out.append(_line(e, "1x long", r["realtime_1x"]))
        out += [_line(e, f"{s['speed']:g}x 1min", s) for s in r["speeds"]]
        kept = r["highest_speed_kept_up"]
        out.append(f"{e:9s} highest speed kept up with: {'none' if kept is None else f'{kept:g}x'}; offline "
                   f"slamnav run {r['offline_realtime_factor']:.1f}x real time\n")
    return "".join(out)


if __name__ == "__main__":
    main()
