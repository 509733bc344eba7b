"""The autopilot's onboard estimate in the recording: its path overlaid, each run minus it as
error series, read back against the known offsets."""

import dataclasses

import numpy as np

import eval_synth as synth
import viz_rrd_tools as rrd_tools
from slamnav.viz.recording import write_recording


def test_onboard_overlay_and_run_minus_onboard(tmp_path):
    truth = synth.truth_trajectory(30.0, 10.0)
    onboard = dataclasses.replace(synth.offset_estimate(truth, dp_n=(1.0, 0.0, -0.5)),
                                  label="onboard")
    log = dataclasses.replace(synth.make_log(truth), onboard=onboard)
    est = synth.offset_estimate(truth, dp_n=(3.0, -1.0, 0.5))
    rrd = write_recording(tmp_path / "run.rrd", log, {"ekf": synth.result(est, "ekf")})
    assert "1 file verified" in rrd_tools.verify(rrd)
    ents = rrd_tools.entity_paths(rrd)
    assert {"/world/onboard/path", "/world/onboard/vehicle", "/map/onboard",
            "/plots/errors/pos/north/ekf_minus_onboard"} <= ents, sorted(ents)
    for comp, want in (("north", 2.0), ("east", -1.0), ("down", 1.0)):
        _t, v = rrd_tools.scalars(rrd, f"/plots/errors/pos/{comp}/ekf_minus_onboard")
        np.testing.assert_allclose(v[:, 0], want, atol=1e-3)
