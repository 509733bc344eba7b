"""Validation of a parsed :class:`~slamnav.sim.scenario.Scenario`: every impossible value raises
:class:`~slamnav.errors.ConfigError` naming its dotted key."""

from __future__ import annotations

import dataclasses
import math

from ..errors import ConfigError
from ..imu_presets import PRESETS
from .scenario import SEGMENT_KEYS, Scenario


def _pos(v, key, src, *, zero=False, finite=True):
    ok = v is not None and (math.isfinite(v) or not finite) and (v >= 0 if zero else v > 0)
    if not ok:
        raise ConfigError(f"must be {'>= 0' if zero else '> 0'}, got {v}", source=src, key=key)


def _check_window(w, key, t_end, src):
    a, b = w
    if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b):
        raise ConfigError(f"window [{a}, {b}] must satisfy 0 <= start < end", source=src, key=key)
    if b > t_end + 1e-9:
        raise ConfigError(f"window [{a}, {b}] lies outside the flight (0 .. {t_end:.1f} s)",
                          source=src, key=key)


def _segments(sc: Scenario, src):
    if not sc.segment:
        raise ConfigError("a scenario needs at least one [[segment]]", source=src, key="segment")
    for i, seg in enumerate(sc.segment):
        key = f"segment[{i}]"
        req, opt = SEGMENT_KEYS[seg.kind]
        allowed = set()
        for group in req + opt:
            allowed.update(group.split("|"))
        given = {f.name for f in dataclasses.fields(seg)
                 if f.name != "kind" and getattr(seg, f.name) is not None}
        for k in sorted(given - allowed):
            raise ConfigError(f"key {k!r} does not apply to a {seg.kind!r} segment "
                              f"(it takes {', '.join(sorted(allowed))})", source=src,
                              key=f"{key}.{k}")
        for group in req + opt:
            names = group.split("|")
            n_given = sum(nm in given for nm in names)
            if n_given > 1:
                raise ConfigError(f"give only one of {', '.join(names)}", source=src,
                                  key=f"{key}.{names[1]}")
            if group in req and n_given == 0:
                raise ConfigError(f"a {seg.kind!r} segment needs {' or '.join(names)}",
                                  source=src, key=f"{key}.{names[0]}")
        for k in ("duration_s", "distance_m", "rate_dps", "radius_m", "turns", "speed_mps",
                  "accel_mps2"):
            if k in given:
                _pos(getattr(seg, k), f"{key}.{k}", src)
        if seg.kind == "climb":
            if seg.climb_m == 0 or not math.isfinite(seg.climb_m):
                raise ConfigError("must be non-zero", source=src, key=f"{key}.climb_m")
            if seg.flight_path_deg is not None and not 0 < seg.flight_path_deg <= 30:
                raise ConfigError("must be in (0, 30] deg (the sign comes from climb_m)",
                                  source=src, key=f"{key}.flight_path_deg")


def validate_scenario(sc: Scenario):
    """Raise ConfigError for the first problem found; returns the flight plan."""
    from .imu_errors import GRADES
    from .plan import make_plan
    src = sc.source or None
    s, af = sc.start, sc.airframe
    if not -85.0 <= s.lat_deg <= 85.0:
        raise ConfigError("must be within [-85, 85]", source=src, key="start.lat_deg")
    for k in ("max_load_g", "max_speed_mps", "min_speed_mps", "max_accel_mps2", "transition_s",
              "max_bank_deg"):
        _pos(getattr(af, k), f"airframe.{k}", src)
    _pos(af.response_time_s, "airframe.response_time_s", src, zero=True)
    if af.max_load_g < 1.0:
        raise ConfigError("must be >= 1 g (level flight needs 1 g)", source=src,
                          key="airframe.max_load_g")
    if not af.min_speed_mps <= s.speed_mps <= af.max_speed_mps:
        raise ConfigError("outside the airframe's speed range", source=src, key="start.speed_mps")
    if abs(s.flight_path_deg) > 30:
        raise ConfigError("must be within [-30, 30] deg", source=src, key="start.flight_path_deg")
    _segments(sc, src)
    try:
        plan = make_plan(sc)
    except ConfigError as e:
        raise ConfigError(str(e).split("] ", 1)[-1], source=src, key=e.key) from None
    T = plan.duration_s
    imu = sc.imu
    _pos(imu.rate_hz, "imu.rate_hz", src)
    if not 50.0 <= imu.rate_hz <= 2000.0:
        raise ConfigError("must be within [50, 2000] Hz", source=src, key="imu.rate_hz")
    if imu.grade not in GRADES:
        raise ConfigError(f"unknown grade {imu.grade!r} (known: {', '.join(GRADES)})",
                          source=src, key="imu.grade")
    if imu.belief is not None and imu.belief not in PRESETS:
        raise ConfigError(f"unknown noise preset {imu.belief!r} (known: {', '.join(PRESETS)})",
                          source=src, key="imu.belief")
    _pos(imu.jitter_s, "imu.jitter_s", src, zero=True)
    if imu.jitter_s > 0.25 / imu.rate_hz:
        raise ConfigError("must be below a quarter of the sample period", source=src,
                          key="imu.jitter_s")
    for f in dataclasses.fields(imu.errors):
        v = getattr(imu.errors, f.name)
        if v is not None:
            _pos(v, f"imu.errors.{f.name}", src, zero=not f.name.endswith(("range_dps",
                                                                           "range_g",
                                                                           "corr_time_s")),
                 finite=not f.name.endswith("corr_time_s"))
    g = sc.gnss
    # checked even when disabled: a file must be valid as written
    _pos(g.rate_hz, "gnss.rate_hz", src)
    if g.rate_hz > 20.0:
        raise ConfigError("must be <= 20 Hz", source=src, key="gnss.rate_hz")
    for k in ("pos_sigma_m", "vel_sigma_mps"):
        for j, v in enumerate(getattr(g, k)):
            _pos(v, f"gnss.{k}[{j}]", src)
    _pos(g.latency_s, "gnss.latency_s", src, zero=True)
    _pos(g.float_sigma_scale, "gnss.float_sigma_scale", src)
    _pos(g.outlier_sigma_m, "gnss.outlier_sigma_m", src)
    if not 0.0 <= g.outlier_prob <= 1.0:
        raise ConfigError("must be within [0, 1]", source=src, key="gnss.outlier_prob")
    for j, w in enumerate(g.outages):
        _check_window(w, f"gnss.outages[{j}]", T, src)
    for j, w in enumerate(g.float_periods):
        _check_window(w, f"gnss.float_periods[{j}]", T, src)
    po = g.periodic_outage
    if po is not None:
        for k in ("length_s", "period_s"):
            _pos(getattr(po, k), f"gnss.periodic_outage.{k}", src)
        _pos(po.first_s, "gnss.periodic_outage.first_s", src, zero=True)
        if po.length_s >= po.period_s:
            raise ConfigError("must be shorter than period_s", source=src,
                              key="gnss.periodic_outage.length_s")
        if po.first_s >= T:
            raise ConfigError("the first outage starts after the flight", source=src,
                              key="gnss.periodic_outage.first_s")
    lm = sc.landmarks
    _pos(lm.count, "landmarks.count", src, zero=True)
    if lm.area_m and (len(lm.area_m) != 4 or lm.area_m[0] >= lm.area_m[1]
                      or lm.area_m[2] >= lm.area_m[3]):
        raise ConfigError("must be [n_min, n_max, e_min, e_max] with min < max", source=src,
                          key="landmarks.area_m")
    _pos(lm.margin_m, "landmarks.margin_m", src, zero=True)
    _pos(lm.post_height_m, "landmarks.post_height_m", src, zero=True)
    for j, se in enumerate(lm.sensor):
        key = f"landmarks.sensor[{j}]"
        for k in ("rate_hz", "max_range_m", "fov_deg", "range_sigma_m", "bearing_sigma_deg",
                  "pixel_sigma_px", "fx", "fy", "width", "height"):
            _pos(getattr(se, k), f"{key}.{k}", src)
        if se.rate_hz > imu.rate_hz:
            raise ConfigError("must not exceed imu.rate_hz", source=src, key=f"{key}.rate_hz")
        if not 0.0 < se.detection_prob <= 1.0:
            raise ConfigError("must be within (0, 1]", source=src, key=f"{key}.detection_prob")
    _pos(sc.terrain.wavelength_m, "terrain.wavelength_m", src)
    _pos(sc.terrain.amplitude_m, "terrain.amplitude_m", src, zero=True)
    _aircraft(sc, src)
    return plan


def _aircraft(sc: Scenario, src) -> None:
    """The aircraft sensors (presets, figures, rates up to the IMU's) and the wind."""
    from .aircraft_specs import resolve
    for name in ("baro", "mag", "airspeed"):
        spec = getattr(sc, name)
        if spec is not None and resolve(spec, src).rate_hz > sc.imu.rate_hz:
            raise ConfigError("must not exceed imu.rate_hz", source=src, key=f"{name}.rate_hz")
    w = sc.wind
    if w is not None:
        for k in ("north_mps", "east_mps"):
            if not math.isfinite(getattr(w, k)):
                raise ConfigError("must be finite", source=src, key=f"wind.{k}")
        _pos(w.gust_sigma_mps, "wind.gust_sigma_mps", src, zero=True)
        _pos(w.gust_length_m, "wind.gust_length_m", src)
        if math.hypot(w.north_mps, w.east_mps) + 3 * w.gust_sigma_mps >= sc.airframe.min_speed_mps:
            raise ConfigError("the wind (mean + 3 sigma gusts) must stay below "
                              "airframe.min_speed_mps", source=src, key="wind")
