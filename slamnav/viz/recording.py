"""``write_recording``: one rerun recording of a flight and its runs, with a blueprint.

Content (entity paths in :mod:`.paths`, described in ``docs/rerun.md``): the truth and every
estimate (and their extra trajectories) as paths and moving vehicle poses in a local ENU frame;
GNSS fixes with outages and rejected fixes marked; true and estimated landmarks with 3σ
covariance ellipsoids and the observation rays; errors versus truth with ±3σ; NEES; the
autopilot's onboard estimate overlaid (``onboard``) and each run minus it; every
diagnostic series of each run; IMU biases; GeoPoints / GeoLineStrings for the map view; events.

Rejected GNSS fixes are taken from a diagnostic series whose name contains ``gnss`` and whose
name or first column name contains ``reject`` (value > 0.5 = rejected) or ``accept`` (value
< 0.5 = rejected; e.g. the EKF's ``gnss_gated`` with column ``accepted``), at the GNSS epochs
(matched within 1 ms).

Writing to a file needs no display (headless-safe); ``spawn=True`` starts a viewer instead.
"""

from __future__ import annotations

import logging
import os
import uuid
from pathlib import Path
from typing import Mapping

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..errors import OutputError, SlamnavError
from ..eval.errors import nav_errors
from ..eval.outage import find_outages
from ..geo import lla_to_ned
from ..types import FlightLog, Trajectory
from . import paths as P
from . import scene, series
from .viewer import has_display

log_ = logging.getLogger(__name__)

APPLICATION_ID = "slamnav"
#: a spawned viewer that does not take the data within this time is given up on (s)
SPAWN_FLUSH_TIMEOUT_S = 30.0


def _origin(log: FlightLog, results: Mapping) -> np.ndarray:
    if log.truth is not None and len(log.truth):
        return np.array(log.truth.lla[0], float)
    for r in results.values():
        return np.array(r.trajectory.lla[0], float)
    if log.gnss is not None and len(log.gnss):
        return np.array(log.gnss.lla[0], float)
    raise SlamnavError("nothing to record: no truth, no results and no GNSS")


def rejected_gnss_mask(log: FlightLog, results: Mapping) -> np.ndarray | None:
    """Boolean mask over ``log.gnss`` of fixes some estimator rejected (see module doc)."""
    if log.gnss is None or len(log.gnss) == 0:
        return None
    mask = None
    for r in results.values():
        for name, ts in r.diagnostics.series.items():
            low = name.lower()
            words = low + " " + " ".join(c.lower() for c in ts.columns[:1])
            if "gnss" not in low or not ("reject" in words or "accept" in words):
                continue
            v = np.asarray(ts.values, float)
            v = v[:, 0] if v.ndim == 2 else v
            bad = v > 0.5 if "reject" in words else v < 0.5
            t_bad = np.asarray(ts.t, float)[bad & np.isfinite(v)]
            if t_bad.size == 0:
                continue
            i = np.clip(np.searchsorted(log.gnss.t, t_bad), 0, len(log.gnss) - 1)
            j = np.clip(i - 1, 0, len(log.gnss) - 1)
            near = np.where(np.abs(log.gnss.t[i] - t_bad) <= np.abs(log.gnss.t[j] - t_bad), i, j)
            near = near[np.abs(log.gnss.t[near] - t_bad) <= 1e-3]
            if mask is None:
                mask = np.zeros(len(log.gnss), bool)
            mask[near] = True
    return mask


def _axis_length(log: FlightLog, origin) -> float:
    """Vehicle axes scaled to the flight's extent (4 % of it, 1..200 m)."""
    ref = log.truth.lla if log.truth is not None else (log.gnss.lla if log.gnss is not None else None)
    if ref is None:
        return 5.0
    ned = lla_to_ned(ref[:: max(1, len(ref) // 500)], origin)
    ext = float(np.ptp(ned[:, :2], axis=0).max()) if len(ned) > 1 else 100.0
    return float(np.clip(0.04 * ext, 1.0, 200.0))


def _view_geometry(log: FlightLog, results: Mapping, origin) -> tuple[np.ndarray, float]:
    """Centre (ENU m) and horizontal extent (m) of the flight, for the camera and the map zoom."""
    ref = log.truth if log.truth is not None else next((r.trajectory for r in results.values()), None)
    lla = ref.lla if ref is not None else (log.gnss.lla if log.gnss is not None else None)
    if lla is None:
        return np.zeros(3), 100.0
    p = scene.enu(lla[:: max(1, len(lla) // 2000)], origin).astype(float)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return 0.5 * (lo + hi), float(max(hi[0] - lo[0], hi[1] - lo[1], 50.0))


def map_zoom(extent_m: float, lat_rad: float, view_px: float = 300.0) -> float:
    """Web-Mercator zoom level that fits ``extent_m`` into about ``view_px`` pixels."""
    z = np.log2(40075016.7 * np.cos(lat_rad) * view_px / (256.0 * extent_m))
    return float(np.clip(z, 2.0, 18.0))


def build_blueprint(names: list[str], extras: dict[str, list[str]], diag: dict[str, list[str]], *,
                    has_nees: bool, has_biases: bool, center=None, extent_m: float = 1000.0,
                    zoom: float = 12.0, t_span: tuple[float, float] | None = None,
                    active_tab: int | str = 0, play_state: str = "paused") -> rrb.Blueprint:
    """3-D view and map on the left; tabs of plots on the right: the paper's Fig. 1 quantities
    for every estimator, then per estimator its 9 error components with ±3σ (and its extra
    trajectories), consistency and GNSS, diagnostics, IMU biases. ``active_tab``: the tab shown
    first (index or name); ``play_state``: the time panel's (``"following"``: the newest data,
    for a live recording)."""
    main = [P.seg(n) for n in names]
    ax = {}
    if t_span is not None:  # plots show the whole flight, not a window around the time cursor
        ax["axis_x"] = rrb.TimeAxis(view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=float(t_span[0])),
            end=rrb.TimeRangeBoundary.absolute(seconds=float(t_span[1]))))

    def tsv(**kw):
        return rrb.TimeSeriesView(**kw, **ax)

    fig1 = rrb.Vertical(
        tsv(origin=f"{P.PLOTS}/errors/pos/north", contents=[f"$origin/{n}" for n in main],
                           name="Δφ: north position error [m]", plot_legend=rrb.PlotLegend("LeftTop")),
        tsv(origin=f"{P.PLOTS}/errors/vel/north", contents=[f"$origin/{n}" for n in main],
                           name="ΔV_x: north velocity error [m/s]", plot_legend=rrb.PlotLegend("LeftTop")),
        name="Fig. 1: Δφ, ΔV_x")
    tabs = [fig1]
    for n in names:
        mine = [P.seg(n), f"{P.seg(n)}_3sigma"]
        for x in extras.get(n, []):
            mine += [P.seg(x), f"{P.seg(x)}_3sigma"]
        views = []
        for g, (title, comps, unit) in P.ERROR_GROUPS.items():
            for c in comps:
                views.append(tsv(
                    origin=f"{P.PLOTS}/errors/{g}/{c}", contents=[f"$origin/{m}" for m in mine],
                    name=f"{c} {title.split()[0]} [{unit}]", plot_legend=rrb.PlotLegend(visible=False)))
        tabs.append(rrb.Grid(*views, grid_columns=3, name=f"{n} ±3σ"))
    cons = [tsv(origin=f"{P.PLOTS}/gnss", name="GNSS available")]
    if has_nees:
        cons.insert(0, tsv(origin=f"{P.PLOTS}/nees", name="NEES (9 dof) and χ² 95%"))
    cons.append(rrb.TextLogView(origin=P.EVENTS, name="events"))
    tabs.append(rrb.Vertical(*cons, name="consistency & GNSS"))
    for n in names:
        ents = diag.get(n, [])[:8]
        if ents:
            tabs.append(rrb.Vertical(
                *[tsv(origin=e, name=e.split("/", 3)[-1]) for e in ents],
                name=f"{n} diagnostics"))
    if has_biases:
        tabs.append(rrb.Vertical(
            tsv(origin=f"{P.PLOTS}/biases/gyro_dph", name="gyro bias [deg/h]"),
            tsv(origin=f"{P.PLOTS}/biases/accel_mg", name="accel bias [mg]"),
            name="IMU biases"))
    c = np.zeros(3) if center is None else np.asarray(center, float)
    eye = rrb.EyeControls3D(kind="Orbital", look_target=c.tolist(), eye_up=[0.0, 0.0, 1.0],
                            position=(c + np.array([0.0, -0.9 * extent_m, 0.7 * extent_m])).tolist())
    left = rrb.Vertical(
        rrb.Spatial3DView(origin=P.WORLD, name="3D (local ENU, m)", eye_controls=eye),
        rrb.MapView(origin=P.MAP, name="map", zoom=zoom),
        row_shares=[3, 2])
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Tabs(*tabs, active_tab=_tab_index(tabs, active_tab)),
                       column_shares=[1, 1]),
        rrb.TimePanel(state="collapsed", timeline=P.TIMELINE, play_state=play_state),
        rrb.SelectionPanel(state="collapsed"), rrb.BlueprintPanel(state="collapsed"),
    )


def _tab_index(tabs: list, tab: int | str) -> int:
    """The index of ``tab`` (an index, or a tab's name: rerun finds only views by name)."""
    if isinstance(tab, int):
        return tab
    names = [str(getattr(t, "name", "")) for t in tabs]
    if tab not in names:
        raise ValueError(f"no tab {tab!r} in the blueprint (tabs: {names})")
    return names.index(tab)


def write_recording(path: Path | None, log: FlightLog, results: Mapping, *,
                    spawn: bool = False) -> Path | None:
    """Record ``log`` and ``results`` (estimator name -> RunResult) to ``path`` (.rrd, written
    atomically), or to a spawned viewer when ``spawn`` (and ``path`` is None). Returns the file
    written, or None when only a viewer was fed."""
    if path is None and not spawn:
        raise SlamnavError("write_recording needs a file path or spawn=True")
    if path is None and not has_display():
        raise SlamnavError("no display to spawn a viewer on: record to a file (--rerun FILE.rrd) "
                           "and see `slamnav view FILE.rrd` for how to look at it")
    origin = _origin(log, results)
    gnss_t = None if log.gnss is None else log.gnss.t
    outages = find_outages(gnss_t, log.t_span)
    names = list(results)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    tmp = None
    # the blueprint needs the diagnostics entity list: compute it before opening the sink
    diag_paths = {n: [P.diag_series(n, s) for s, ts in r.diagnostics.series.items() if len(ts.t)]
                  for n, r in results.items()}
    has_nees = any(r.trajectory.nav_cov is not None for r in results.values()) and log.truth is not None
    has_bias = any(r.trajectory.gyro_bias is not None or r.trajectory.accel_bias is not None
                   for r in results.values())
    center, extent = _view_geometry(log, results, origin)
    extras = {n: [f"{n}/{x}" for x in r.extra_trajectories] for n, r in results.items()}
    bp = build_blueprint(names, extras, diag_paths, has_nees=has_nees, has_biases=has_bias,
                         center=center, extent_m=extent, zoom=map_zoom(extent, float(origin[0])),
                         t_span=log.t_span)
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}.rrd")
        rec.save(tmp, default_blueprint=bp)
    else:
        rec.spawn(default_blueprint=bp)
    try:
        _log_all(rec, log, results, origin, outages)
        rec.flush(timeout_sec=SPAWN_FLUSH_TIMEOUT_S if path is None else 1e38)
    except RuntimeError as e:  # rerun's file writer failed (disk full, ...)
        if tmp is None:
            raise
        _disconnect_bounded(rec)
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write the recording ({e}; "
                          f"{_os_reason(path.parent)})", path=path) from None
    except BaseException:
        rec.disconnect()
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise
    rec.disconnect()
    if tmp is not None:
        os.replace(tmp, path)
        log_.info("rerun recording written to %s", path)
        return path
    return None


#: how long the disconnect of a recording whose file writer failed may take, s
FAILED_WRITER_DISCONNECT_S = 10.0


def _disconnect_bounded(rec) -> None:
    """Disconnect a recording whose file writer died, without waiting forever for it: the
    disconnect runs in a daemon thread joined for at most FAILED_WRITER_DISCONNECT_S."""
    import threading
    t = threading.Thread(target=rec.disconnect, name="rerun-disconnect", daemon=True)
    t.start()
    t.join(FAILED_WRITER_DISCONNECT_S)
    if t.is_alive():
        log_.warning("rerun did not release the failed recording within %.0f s; abandoned",
                     FAILED_WRITER_DISCONNECT_S)


def _os_reason(folder: Path) -> str:
    """A guess at why rerun's writer stopped: the free space of ``folder``."""
    try:
        st = os.statvfs(folder)
    except OSError as e:
        return e.strerror or str(e)
    return f"{st.f_bavail * st.f_frsize / 1e6:.1f} MB free there"


def _log_vs_onboard(rec, log: FlightLog, name: str, tr: Trajectory, k: int) -> None:
    """The run minus the autopilot's onboard estimate, as error series."""
    if log.onboard is None:
        return
    from ..eval.onboard import vs_onboard
    err = vs_onboard(tr, log.onboard)
    if err is not None:
        series.log_errors(rec, f"{name}_minus_{P.ONBOARD}", err, k)


def _log_all(rec, log: FlightLog, results: Mapping, origin, outages) -> None:
    rec.log(P.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    axis = _axis_length(log, origin)
    if log.truth is not None:
        scene.log_trajectory(rec, P.TRUTH, log.truth, origin, 0, axis)
    if log.onboard is not None and len(log.onboard):
        scene.log_trajectory(rec, P.ONBOARD, log.onboard, origin, len(results) + 1, axis)
    scene.log_gnss(rec, log, origin, outages, rejected_gnss_mask(log, results))
    if log.gnss is not None:
        series.log_gnss_availability(rec, log.gnss.t, outages, log.t_span)
    scene.log_landmarks_truth(rec, log.landmarks_truth, origin)
    for k, (name, r) in enumerate(results.items()):
        trajs: dict[str, Trajectory] = {name: r.trajectory}
        trajs.update({f"{name}/{x}": tr for x, tr in r.extra_trajectories.items()})
        for j, (tn, tr) in enumerate(trajs.items()):
            scene.log_trajectory(rec, tn, tr, origin, k + j, axis if tn == name else 0.6 * axis)
            if log.truth is not None:
                try:
                    err = nav_errors(tr, log.truth)
                except SlamnavError as e:
                    log_.warning("no errors for %s: %s", tn, e)
                    continue
                series.log_errors(rec, tn, err, k + j)
                if tn == name:
                    series.log_nees(rec, tn, err, tr, k)
        _log_vs_onboard(rec, log, name, r.trajectory, k)
        series.log_biases(rec, name, r.trajectory, k, log.imu_errors_truth)
        series.log_diagnostics(rec, name, r.diagnostics, k)
        if r.landmark_map is not None:
            scene.log_map(rec, name, r.landmark_map, origin, k)
    if log.landmarks:
        lm = None
        src = log.landmarks_truth
        if src is None:
            src = next((r.landmark_map for r in results.values() if r.landmark_map is not None), None)
        if src is not None and len(src):
            ned = lla_to_ned(src.lla, origin)
            lm = {int(i): ned[j] for j, i in enumerate(src.landmark_id)}
        pose = log.truth if log.truth is not None else \
            next((r.trajectory for r in results.values()), None)
        if pose is not None:
            scene.log_observation_rays(rec, log, pose, origin, lm)
