"""Offline analysis of recorded bags (``his analyze``): the MEM recomputed from
VehicleState and compared with the recorded ModeEnergy, the NN detector on
SuspensionMeasurement, and figures."""

from his.analyze.bag_mem import analyze_mem, compare, read_mode_energy, read_states

__all__ = ['analyze_mem', 'compare', 'read_mode_energy', 'read_states']
