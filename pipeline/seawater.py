"""In-situ sea-water density from a vehicle's CTD, by TEOS-10 (IOC, SCOR and IAPSO, *The international
thermodynamic equation of seawater – 2010*, Manual and Guides 56, UNESCO, 2010) through the Gibbs-SeaWater
toolbox (McDougall and Barker 2011, ``gsw``).

The buoyancy of Eq. 2.3's hydrostatic terms is B = ρ g V with ρ the density of the water the vehicle is in;
the reference takes one ρ for the whole mission. An LRAUV's CTD (``CTD_NeilBrown`` or ``CTD_Seabird``) logs
the in-situ temperature and the practical salinity, from which the in-situ density follows.
"""
from __future__ import annotations

import gsw
import numpy as np

DBAR_PER_PA = 1e-4


def sea_pressure_dbar(depth_m: np.ndarray, rho: float, g: float) -> np.ndarray:
    """Sea pressure [dbar] at ``depth_m`` [m, positive down]: ρ g z, with the vehicle file's ρ and g.

    The column's own density profile and gravity's change with latitude move it by well under 1 %, which
    moves the density by less than 0.002 kg/m³ over an LRAUV's depth range."""
    return rho * g * np.asarray(depth_m, dtype=float) * DBAR_PER_PA


def in_situ_density(temperature_c: np.ndarray, practical_salinity: np.ndarray, depth_m: np.ndarray,
                    rho: float, g: float) -> np.ndarray:
    """In-situ density [kg/m³] from in-situ temperature [°C, ITS-90], practical salinity [PSS-78] and depth
    [m, positive down]; NaN where an input is.

    TEOS-10: reference salinity S_R = (35.16504/35) S_P for the absolute salinity (the anomaly, at most a few
    hundredths of g/kg in the open ocean, needs the position and an atlas, and moves ρ by less than
    0.02 kg/m³), conservative temperature from the in-situ one, and ρ(S_A, Θ, p) of the 75-term expression."""
    pressure = sea_pressure_dbar(depth_m, rho, g)
    absolute = gsw.SR_from_SP(np.asarray(practical_salinity, dtype=float))
    conservative = gsw.CT_from_t(absolute, np.asarray(temperature_c, dtype=float), pressure)
    return np.asarray(gsw.rho(absolute, conservative, pressure), dtype=float)


__all__ = ["in_situ_density", "sea_pressure_dbar"]
