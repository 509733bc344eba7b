"""The International Standard Atmosphere (ISO 2533 / ICAO Doc 7488), troposphere: pressure
altitude from static pressure, and true airspeed from equivalent airspeed and the air's state.
Pure functions of the models, used by the autopilot-log readers."""

from __future__ import annotations

import numpy as np

ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_K_PER_M = 0.0065
ISA_R_J_PER_KG_K = 287.05287
ISA_G0 = 9.80665
#: sea-level density (kg/m^3)
ISA_RHO0 = 1.225
C_TO_K = 273.15


def pressure_altitude_m(p_pa: np.ndarray) -> np.ndarray:
    """ISA pressure altitude (m) of a static pressure (Pa), troposphere formula."""
    expo = ISA_R_J_PER_KG_K * ISA_LAPSE_K_PER_M / ISA_G0
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (np.asarray(p_pa, float) / ISA_P0_PA) ** expo)


def eas_to_tas(eas_mps: np.ndarray, p_pa: np.ndarray, temp_c: np.ndarray) -> np.ndarray:
    """True airspeed from equivalent airspeed and the air's static pressure and temperature
    (density ``p / (R T)``)."""
    rho = np.asarray(p_pa, float) / (ISA_R_J_PER_KG_K * (np.asarray(temp_c, float) + C_TO_K))
    return np.asarray(eas_mps, float) * np.sqrt(ISA_RHO0 / rho)
