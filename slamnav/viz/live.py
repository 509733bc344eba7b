"""The live rerun recording of ``slamnav live``: the offline recordings' blueprint
(:func:`slamnav.viz.recording.build_blueprint`) and entity paths (:mod:`.paths`), fed chunk by
chunk while the run goes on.

- ``--rerun FILE.rrd``: written to ``.FILE.rrd.tmp-PID.rrd`` meanwhile, renamed at the end;
- ``--rerun-serve``: a gRPC server in this process; a viewer connects with
  ``rerun --connect <url>`` (the URL is announced on stderr).

Content per chunk (about once a second): the vehicle pose at every row (decimated to
:data:`POSES_PER_CHUNK`), the path so far (one point per :data:`PATH_STEP_S`, at most
:data:`MAX_PATH_POINTS`: older points are thinned), its map track, the IMU biases, and the
diagnostics ``update_latency`` and ``backlog`` (s).
"""

from __future__ import annotations

import logging
import os
import uuid
from pathlib import Path
from typing import Callable

import numpy as np
import rerun as rr

from ..frames import R_nb_to_enu_flu, dcm_to_quat, quat_to_dcm
from ..types import Trajectory
from . import paths as P
from . import series
from .recording import APPLICATION_ID, build_blueprint
from .scene import decimate, enu, ui

log_ = logging.getLogger(__name__)

POSES_PER_CHUNK = 50
PATH_STEP_S = 0.5
MAX_PATH_POINTS = 20_000
AXIS_LENGTH_M = 20.0


class LiveRecording:
    def __init__(self, path: Path | None, *, serve: bool, name: str = "ekf",
                 announce: Callable[[str], None] = lambda s: None):
        self.name, self.path = name, None if path is None else Path(path)
        self._diag = [P.diag_series(name, "update_latency"), P.diag_series(name, "backlog")]
        # live: no truth, so no error plots; the diagnostics first, the time cursor following
        bp = build_blueprint([name], {}, {name: self._diag}, has_nees=False, has_biases=True,
                             extent_m=2000.0, zoom=14.0, active_tab=f"{name} diagnostics",
                             play_state="following")
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
        self._tmp = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}.rrd")
            self.rec.save(self._tmp, default_blueprint=bp)
        if serve:
            url = self.rec.serve_grpc(default_blueprint=bp)
            announce(f"rerun: live recording served; view it with: rerun --connect {url}")
        self.rec.log(P.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        veh = P.traj_vehicle(name)
        self.rec.log(veh, rr.TransformAxes3D(AXIS_LENGTH_M), static=True)
        self.rec.log(f"{veh}/body", rr.Boxes3D(half_sizes=[[10.0, 6.0, 1.6]],
                                               colors=[P.color(name)]), static=True)
        self._origin: np.ndarray | None = None
        self._path_t, self._path_p, self._path_ll = [], [], []

    def chunk(self, tr: Trajectory) -> None:
        """Rows just written to live.csv."""
        if len(tr) == 0:
            return
        if self._origin is None:
            self._origin = np.array(tr.lla[0])
        p = enu(tr.lla, self._origin)
        j = decimate(len(tr), POSES_PER_CHUNK)
        q = dcm_to_quat(R_nb_to_enu_flu(quat_to_dcm(tr.q_nb[j])))
        self.rec.send_columns(P.traj_vehicle(self.name),
                              indexes=[rr.TimeColumn(P.TIMELINE, duration=tr.t[j])],
                              columns=rr.Transform3D.columns(translation=p[j],
                                                             quaternion=q[:, [1, 2, 3, 0]]))
        self._grow_path(tr, p)
        series.log_biases(self.rec, self.name, tr, 0, None)

    def _grow_path(self, tr: Trajectory, p: np.ndarray) -> None:
        for k in range(len(tr)):
            if not self._path_t or tr.t[k] - self._path_t[-1] >= PATH_STEP_S:
                self._path_t.append(float(tr.t[k]))
                self._path_p.append(p[k])
                self._path_ll.append(np.degrees(tr.lla[k, :2]))
        if len(self._path_t) > MAX_PATH_POINTS:  # thin the older half
            h = len(self._path_t) // 2
            for a in (self._path_t, self._path_p, self._path_ll):
                a[:h] = a[:h:2]
        col = P.color(self.name)
        self.rec.set_time(P.TIMELINE, duration=float(tr.t[-1]))
        self.rec.log(P.traj_path(self.name), rr.LineStrips3D([np.array(self._path_p)],
                                                             colors=[col], radii=[ui(1.5)]))
        self.rec.log(P.map_track(self.name), rr.GeoLineStrings(
            lat_lon=[np.array(self._path_ll)], colors=[col], radii=[ui(2.0)]))

    def diagnostics(self, t: float, latency_s: float | None, backlog_s: float) -> None:
        self.rec.set_time(P.TIMELINE, duration=float(t))
        if latency_s is not None:
            self.rec.log(self._diag[0], rr.Scalars(latency_s))
        self.rec.log(self._diag[1], rr.Scalars(backlog_s))

    def close(self) -> None:
        self.rec.flush(timeout_sec=30.0)
        self.rec.disconnect()
        if self._tmp is not None:
            os.replace(self._tmp, self.path)
            log_.info("live rerun recording written to %s", self.path)
