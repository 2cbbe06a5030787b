"""Simulated vehicle plant node: integrates a linear vehicle model on a road and publishes VehicleState, SuspensionMeasurement and /clock."""
