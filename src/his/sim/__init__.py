"""Time-domain simulation of the linear vehicle models on a road."""

from his.sim.plant import LinearPlant, PlantSample, simulate

__all__ = ['LinearPlant', 'PlantSample', 'simulate']
