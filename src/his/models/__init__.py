"""Linear vehicle models (7-DOF full car, 4-DOF pitch- and roll-plane half cars)."""

from his.models.linear import LinearVehicleModel, build_model

__all__ = ['LinearVehicleModel', 'build_model']
