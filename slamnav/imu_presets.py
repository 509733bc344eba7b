"""IMU grade presets (the noise model an estimator believes, and the simulator's defaults).

Values are in the boundary units of docs/conventions.md. Sources (typical data-sheet figures; a preset
is a class of sensor, not one part number):

- ``navigation``: ring-laser-gyro navigation grade, Honeywell HG9900 class (gyro bias stability
  0.003 deg/h, ARW 0.002 deg/sqrt(h); accelerometer bias 25 ug).
- ``tactical``: Honeywell HG1700-AG58 class (gyro bias 1 deg/h, ARW 0.125 deg/sqrt(h);
  accelerometer bias 1 mg, VRW 0.03 m/s/sqrt(h)).
- ``industrial-mems``: Analog Devices ADIS16465 class (gyro in-run bias stability 2 deg/h,
  ARW 0.15 deg/sqrt(h); accelerometer in-run stability 3.6 ug, VRW 0.037 m/s/sqrt(h)); the bias
  sigma here is the residual turn-on bias after factory calibration, larger than the in-run figure.
- ``consumer-mems``: TDK InvenSense ICM-20602 class (gyro noise 4 mdps/sqrt(Hz) -> 0.24
  deg/sqrt(h); accelerometer noise 100 ug/sqrt(Hz) -> 0.059 m/s/sqrt(h); zero-rate offset after
  a static calibration ~0.05 deg/s, accelerometer offset ~10 mg).

What the bias figures mean: each preset gives ONE bias figure per instrument,
``*_bias_sigma_*``, and no turn-on part (``*_bias_turn_on_*`` = 0) and no misalignment sigma
(unknown: the estimator's default): estimators drive a first-order Gauss-Markov bias of that
sigma (``bias_corr_time_s``) and start from it, the meaning these presets always had. The figure
is the larger, turn-on (repeatability) one of the cited data sheet, so the presets stay
conservative. They were not split into turn-on and in-run parts: on the real handheld walk
(consumer MEMS, docs/ekf.md) the split consumer figures (180 deg/h turn-on, 10 deg/h in-run)
coast 10 s without GNSS to 5.2 m where the single 180 deg/h Gauss-Markov sigma gives 0.9 m (real
MEMS biases wander with temperature far more than a data sheet's in-run figure). A user whose
data sheet lists both gives them explicitly (``gyro_bias_turn_on_deg_per_h``,
``accel_bias_turn_on_mg`` with the in-run figure as ``*_bias_sigma_*``;
docs/bring_your_own_flight.md).
"""

from __future__ import annotations

import math
from types import MappingProxyType

from .errors import ConfigError
from .types import ImuNoiseSpec

NOISE_KEYS = (
    "gyro_arw_deg_per_sqrt_h",
    "accel_vrw_mps_per_sqrt_h",
    "gyro_bias_sigma_deg_per_h",
    "accel_bias_sigma_mg",
    "bias_corr_time_s",
    "gyro_scale_sigma_ppm",
    "accel_scale_sigma_ppm",
    "gyro_bias_turn_on_deg_per_h",
    "accel_bias_turn_on_mg",
    "gyro_misalign_sigma_mrad",
    "accel_misalign_sigma_mrad",
)

#: keys a spec without a preset may leave out (scale 0, turn-on 0, misalignment unknown)
OPTIONAL_KEYS = ("gyro_scale_sigma_ppm", "accel_scale_sigma_ppm", "gyro_bias_turn_on_deg_per_h",
                 "accel_bias_turn_on_mg", "gyro_misalign_sigma_mrad", "accel_misalign_sigma_mrad")

PRESETS = MappingProxyType({
    "navigation": MappingProxyType({
        "gyro_arw_deg_per_sqrt_h": 0.002, "accel_vrw_mps_per_sqrt_h": 0.01,
        "gyro_bias_sigma_deg_per_h": 0.003, "accel_bias_sigma_mg": 0.025,
        "bias_corr_time_s": 3600.0, "gyro_scale_sigma_ppm": 5.0, "accel_scale_sigma_ppm": 100.0,
    }),
    "tactical": MappingProxyType({
        "gyro_arw_deg_per_sqrt_h": 0.125, "accel_vrw_mps_per_sqrt_h": 0.03,
        "gyro_bias_sigma_deg_per_h": 1.0, "accel_bias_sigma_mg": 1.0,
        "bias_corr_time_s": 3600.0, "gyro_scale_sigma_ppm": 150.0, "accel_scale_sigma_ppm": 300.0,
    }),
    "industrial-mems": MappingProxyType({
        "gyro_arw_deg_per_sqrt_h": 0.15, "accel_vrw_mps_per_sqrt_h": 0.037,
        "gyro_bias_sigma_deg_per_h": 10.0, "accel_bias_sigma_mg": 1.0,
        "bias_corr_time_s": 1000.0, "gyro_scale_sigma_ppm": 1000.0, "accel_scale_sigma_ppm": 1000.0,
    }),
    "consumer-mems": MappingProxyType({
        "gyro_arw_deg_per_sqrt_h": 0.24, "accel_vrw_mps_per_sqrt_h": 0.059,
        "gyro_bias_sigma_deg_per_h": 180.0, "accel_bias_sigma_mg": 10.0,
        "bias_corr_time_s": 300.0, "gyro_scale_sigma_ppm": 5000.0, "accel_scale_sigma_ppm": 5000.0,
    }),
})


#: plausible range of each explicit noise key, (low, high, low allowed): far wider than any real
#: IMU (the worst consumer MEMS sit two decades inside), narrow enough that a typo (0, 1e308, a
#: value in the wrong unit by 1e6) is refused before it overflows a covariance
PLAUSIBLE = MappingProxyType({
    "gyro_arw_deg_per_sqrt_h": (0.0, 100.0, False),
    "accel_vrw_mps_per_sqrt_h": (0.0, 100.0, False),
    "gyro_bias_sigma_deg_per_h": (0.0, 1e5, False),
    "accel_bias_sigma_mg": (0.0, 1000.0, False),
    "bias_corr_time_s": (1.0, 1e9, True),
    "gyro_scale_sigma_ppm": (0.0, 1e5, True),
    "accel_scale_sigma_ppm": (0.0, 1e5, True),
    "gyro_bias_turn_on_deg_per_h": (0.0, 1e5, True),
    "accel_bias_turn_on_mg": (0.0, 1000.0, True),
    "gyro_misalign_sigma_mrad": (0.0, 100.0, True),
    "accel_misalign_sigma_mrad": (0.0, 100.0, True),
})


def check_noise_value(key: str, value: float, *, source: str | None = None) -> None:
    """Raise ConfigError naming ``key`` unless ``value`` is in its :data:`PLAUSIBLE` range.
    ``bias_corr_time_s = inf`` is accepted: a random-walk bias."""
    lo, hi, lo_ok = PLAUSIBLE[key]
    if key == "bias_corr_time_s" and value == math.inf:
        return
    if not (math.isfinite(value) and (value >= lo if lo_ok else value > lo) and value <= hi):
        extra = " or inf (random walk)" if key == "bias_corr_time_s" else ""
        raise ConfigError(f"{key} must be {'>=' if lo_ok else '>'} {lo:g} and <= {hi:g}{extra} "
                          f"(a plausible IMU), got {value:g}", source=source, key=key)


def noise_from_spec(spec: dict, *, source: str | None = None) -> ImuNoiseSpec:
    """Build an :class:`ImuNoiseSpec` from ``{"preset": NAME, <explicit keys>...}``.

    Explicit keys override the preset; with no preset every key except :data:`OPTIONAL_KEYS`
    must be given. ``bias_corr_time_s = inf`` (TOML ``inf``) is the random walk (as any value
    above 1e7 s): the bias std grows to the bias sigma in one hour. Unknown keys, unknown
    presets and values outside :data:`PLAUSIBLE` (0 for a noise density or bias sigma, negative,
    non-finite but that ``inf``, absurdly large) raise :class:`ConfigError`
    naming the key."""
    spec = dict(spec)
    preset = spec.pop("preset", None)
    for k in spec:
        if k not in NOISE_KEYS:
            raise ConfigError(f"unknown IMU noise key {k!r} (known: {', '.join(NOISE_KEYS)})",
                              source=source, key=k)
    values: dict[str, float] = {}
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"unknown IMU noise preset {preset!r} (known: {', '.join(PRESETS)})",
                              source=source, key="preset")
        values.update(PRESETS[preset])
    for k, v in spec.items():
        try:
            values[k] = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{k} must be a number, got {v!r}", source=source, key=k) from None
    missing = [k for k in NOISE_KEYS if k not in values and k not in OPTIONAL_KEYS]
    if missing:
        raise ConfigError(f"IMU noise misses {', '.join(missing)} and names no preset",
                          source=source, key=missing[0])
    for k, v in values.items():
        check_noise_value(k, v, source=source)
    return ImuNoiseSpec.from_boundary_units(**values, preset=preset)


def _check_value(key: str, v: float, source: str | None) -> None:
    if key == "bias_corr_time_s":
        if not v > 0:  # NaN fails too
            raise ConfigError(f"{key} must be > 0 s (inf: a random walk), got {v}",
                              source=source, key=key)
    elif not math.isfinite(v) or v < 0:
        raise ConfigError(f"{key} must be a finite number >= 0, got {v}", source=source, key=key)


def preset(name: str) -> ImuNoiseSpec:
    return noise_from_spec({"preset": name})
