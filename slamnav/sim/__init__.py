"""Flight simulator: guided UAV flights over WGS-84, the paper's instrument-error model, GNSS
and landmark sensors (issue 3, ``docs/simulator.md``).

Public API::

    scenario_path(name_or_path) -> Path          # "paper_uav" -> the shipped paper_uav.toml
    load_scenario(path) -> Scenario              # validated; ConfigError names the key
    simulate(scenario, *, seed=0, duration_s=None, progress=NULL_PROGRESS) -> FlightLog
    write_simulation(log, out_dir) -> dict[str, Path]
    simulate_scenario(name, seed, out_dir, progress) -> (FlightLog, Path of flight.h5)
"""

from .scenario import Scenario
from .scenario_io import load_scenario, loads_scenario, scenario_path
from .simulate import simulate, simulate_scenario, write_simulation

__all__ = ["Scenario", "load_scenario", "loads_scenario", "scenario_path", "simulate",
           "simulate_scenario", "write_simulation"]
