"""Simulated vehicle plant node.

Integrates a linear vehicle model on a road and publishes VehicleState,
SuspensionMeasurement and /clock.
"""
