"""The short GNSS denial the graph's aircraft-sensor tests fly: ``gnss_denied`` cut to 120 s,
60 s of GNSS then 60 s denied, seed 1 (simulated once per test session)."""

from __future__ import annotations

from functools import lru_cache

from slamnav.resources import shipped_path

DENIAL = (60.0, 120.0)


@lru_cache(maxsize=1)
def short_denial():
    from slamnav.sim import loads_scenario, simulate
    txt = shipped_path("gnss_denied.toml").read_text().replace(
        "outages = [[200.0, 380.05]]", "outages = [[60.0, 120.0]]")
    return simulate(loads_scenario(txt), seed=1, duration_s=120.0)
