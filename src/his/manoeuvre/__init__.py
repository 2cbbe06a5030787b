"""Driver inputs ``driver(t) -> (delta_sw rad, ax_demand m/s^2)``.

Fishhook, slalom (sine steer) and brake + step steer; see :mod:`his.manoeuvre.profiles`.
"""

from his.manoeuvre.profiles import (
    BrakeSteerDriver,
    FishhookDriver,
    Ramps,
    SineSteerDriver,
    driver_from_config,
    slalom,
    slalom_amplitude,
)

__all__ = ['BrakeSteerDriver', 'FishhookDriver', 'Ramps', 'SineSteerDriver',
           'driver_from_config', 'slalom', 'slalom_amplitude']
