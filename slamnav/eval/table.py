"""Comparison tables of metrics (plain text for the terminal, Markdown for reports).

Numbers are shown with :func:`fmt` (4 significant digits); a report made from a metrics dict
therefore shows exactly ``fmt(metrics[key])``.
"""

from __future__ import annotations

import math
from typing import Mapping

#: (metrics key, row label) shown in comparison tables, in order; absent keys are skipped
TABLE_ROWS: tuple[tuple[str, str], ...] = (
    ("pos_h_rmse_m", "horizontal position RMSE [m]"),
    ("pos_v_rmse_m", "vertical position RMSE [m]"),
    ("pos_h_max_m", "max horizontal error [m]"),
    ("dlat_rmse_arcsec", "Δφ RMSE [arcsec]"),
    ("dlon_rmse_arcsec", "Δλ RMSE [arcsec]"),
    ("vel_rmse_mps", "velocity RMSE [m/s]"),
    ("att_rmse_deg", "attitude RMSE [deg]"),
    ("roll_rmse_deg", "roll RMSE [deg]"),
    ("pitch_rmse_deg", "pitch RMSE [deg]"),
    ("yaw_rmse_deg", "yaw RMSE [deg]"),
    ("ate_m", "ATE [m]"),
    ("ate_aligned_m", "ATE after rigid alignment [m]"),
    ("rpe_10s_trans_m", "RPE 10 s translation [m]"),
    ("rpe_10s_rot_deg", "RPE 10 s rotation [deg]"),
    ("nees_mean", "NEES mean (9 dof; ideal 9)"),
    ("nees_frac_in_95", "NEES fraction in 95% χ² band"),
    ("nees_diag_mean", "NEES from sigmas (9 dof)"),
    ("outage_count", "GNSS outages"),
    ("outage_max_h_rms_m", "outage: RMS of max horiz. error [m]"),
    ("outage_end_h_mean_m", "outage: mean end horiz. error [m]"),
    ("map_rmse_m", "map RMSE [m]"),
    ("map_matched", "landmarks matched"),
    ("map_nees_mean", "map NEES mean (3 dof)"),
    ("gyro_bias_err_dph", "gyro bias error [deg/h]"),
    ("accel_bias_err_mg", "accel bias error [mg]"),
    ("gyro_bias_level_err_dph", "gyro bias error, level-flight effective [deg/h]"),
    ("accel_bias_level_err_mg", "accel bias error, level-flight effective [mg]"),
    ("vs_onboard/pos_h_rms_m", "minus onboard: horizontal RMS [m]"),
    ("vs_onboard/pos_v_rms_m", "minus onboard: vertical RMS [m]"),
    ("vs_onboard/vel_rms_mps", "minus onboard: velocity RMS [m/s]"),
    ("vs_onboard/att_rms_deg", "minus onboard: attitude RMS [deg]"),
    ("vs_onboard/yaw_max_deg", "minus onboard: max yaw difference [deg]"),
    ("wall_s", "wall time [s]"),
    ("truth_lacks", "truth lacks (not scored)"),
)


def fmt(v) -> str:
    """4 significant digits for floats, integers as they are, '—' for missing/NaN."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "—"
        return f"{v:.4g}"
    return str(v)


def _rows(metrics: Mapping[str, Mapping]) -> list[tuple[str, list[str]]]:
    rows = []
    for key, label in TABLE_ROWS:
        if any(key in m for m in metrics.values()):
            rows.append((label, [fmt(m.get(key)) for m in metrics.values()]))
    return rows


def text_table(metrics: Mapping[str, Mapping]) -> str:
    """Fixed-width table: one column per run (keyed by its label)."""
    names = list(metrics)
    rows = _rows(metrics)
    w0 = max([len("metric")] + [len(r[0]) for r in rows])
    ws = [max([len(n)] + [len(r[1][j]) for r in rows]) for j, n in enumerate(names)]
    line = "  ".join(["metric".ljust(w0)] + [n.rjust(w) for n, w in zip(names, ws)])
    out = [line, "-" * len(line)]
    for label, vals in rows:
        out.append("  ".join([label.ljust(w0)] + [v.rjust(w) for v, w in zip(vals, ws)]))
    return "\n".join(out)


def markdown_table(metrics: Mapping[str, Mapping]) -> str:
    names = list(metrics)
    out = ["| metric | " + " | ".join(names) + " |",
           "|---|" + "|".join("---:" for _ in names) + "|"]
    for label, vals in _rows(metrics):
        out.append(f"| {label} | " + " | ".join(vals) + " |")
    return "\n".join(out)


def outage_markdown(metrics: Mapping[str, Mapping]) -> str:
    """Per-outage table (KF-GINS protocol): one row per outage, maximum / end horizontal error
    per run, from the ``outage_<k>_*`` keys; '' when no run has an outage."""
    n = max((int(m.get("outage_count") or 0) for m in metrics.values()), default=0)
    if n == 0:
        return ""
    names = list(metrics)
    out = ["| outage | " + " | ".join(f"{x} max / end [m]" for x in names) + " |",
           "|---|" + "|".join("---:" for _ in names) + "|"]
    ref = next(m for m in metrics.values() if int(m.get("outage_count") or 0) == n)
    for k in range(n):
        t0, dur = ref.get(f"outage_{k}_start_s"), ref.get(f"outage_{k}_dur_s")
        when = f"#{k}: {fmt(t0)} s + {fmt(dur)} s" if t0 is not None else f"#{k}"
        cells = [f"{fmt(m.get(f'outage_{k}_max_h_m'))} / {fmt(m.get(f'outage_{k}_end_h_m'))}"
                 for m in metrics.values()]
        out.append(f"| {when} | " + " | ".join(cells) + " |")
    return "\n".join(out)
