"""The one validator of the configuration sections, called from each section's ``__post_init__``.

A section is checked when it is built, whether from a TOML file (:func:`slamnav.config.load_config`)
or directly by a script (``EkfConfig(states="ins15")``): there is no second, load-time-only pass.
A bad value raises :class:`~slamnav.errors.ConfigError` naming the dotted key; the loader adds the
file and the line.

Optional values are ``float | None`` (None: derived from the IMU noise spec). The TOML files
written before the ``None`` form said "from the spec" with a sentinel (a negative number, or 0
for some keys); :func:`legacy_none` maps those sentinels to None so that such a file loads to the
same configuration and runs the same.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable

from ..errors import ConfigError

#: largest 1-sigma any configuration key may give (m, m/s, deg, ppm, mrad ...): far beyond a
#: meaningful prior, small enough that its square and inverse stay finite
MAX_CONFIG_SIGMA = 1e6


class SectionChecker:
    """Checks of one section's fields; every failure names ``section.key``."""

    def __init__(self, obj, section: str):
        self.obj, self.section = obj, section

    def fail(self, key: str, msg: str):
        raise ConfigError(msg, key=f"{self.section}.{key}")

    def _each(self, keys: Iterable[str], ok, msg: str) -> None:
        for k in keys:
            v = getattr(self.obj, k)
            if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool)
                                      and ok(v)):
                self.fail(k, f"{msg}, got {v!r}")

    def positive(self, *keys: str) -> None:
        self._each(keys, lambda v: math.isfinite(v) and v > 0, "must be a finite number > 0")

    def nonnegative(self, *keys: str) -> None:
        self._each(keys, lambda v: math.isfinite(v) and v >= 0, "must be a finite number >= 0")

    def finite(self, *keys: str) -> None:
        self._each(keys, math.isfinite, "must be a finite number")

    def one_of(self, key: str, allowed: Iterable[str]) -> None:
        allowed = tuple(allowed)
        if getattr(self.obj, key) not in allowed:
            self.fail(key, f"must be one of {', '.join(allowed)}, got {getattr(self.obj, key)!r}")

    def sigmas_bounded(self) -> None:
        """Every ``*sigma*`` number of the section has a magnitude <= MAX_CONFIG_SIGMA."""
        for f in dataclasses.fields(self.obj):
            v = getattr(self.obj, f.name)
            if "sigma" not in f.name or v is None:
                continue
            vals = v if isinstance(v, tuple) else (v,)
            if any(isinstance(x, float) and not abs(x) <= MAX_CONFIG_SIGMA for x in vals):
                self.fail(f.name, f"a 1-sigma must be finite and <= {MAX_CONFIG_SIGMA:g} in "
                                  f"magnitude, got {v}")


def legacy_none(obj, negative: Iterable[str] = (), zero: Iterable[str] = ()) -> None:
    """Set to None (on the frozen ``obj``) the fields holding an old sentinel: a negative value
    for the ``negative`` keys, 0 for the ``zero`` keys (each meant "from the IMU noise spec")."""
    for k in negative:
        v = getattr(obj, k)
        if isinstance(v, (int, float)) and v < 0:
            object.__setattr__(obj, k, None)
    for k in zero:
        if getattr(obj, k) == 0:
            object.__setattr__(obj, k, None)
