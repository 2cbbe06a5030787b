"""Vehicle parameter sets, stored as YAML data files named after their source."""

from his.params.vehicle import (
    VehicleParams,
    available_vehicles,
    load_vehicle,
    vehicle_from_mapping,
)

__all__ = ['VehicleParams', 'available_vehicles', 'load_vehicle', 'vehicle_from_mapping']
