"""Plant samples (:mod:`his.sim.plants`) to VehicleState / SuspensionMeasurement messages."""

import numpy as np

from his_ros.convert import fill_state


def state_filler(plant):
    """``fill(msg, sample, frame_id, stamp) -> msg`` for the VehicleState of ``plant``."""
    if plant.model_id == '7dof':
        def fill(msg, sample, frame_id, stamp):
            return fill_state(msg, sample, '7dof', frame_id, stamp)
        return fill
    steering_ratio = plant.car.steering_ratio

    def fill_10dof(msg, s, frame_id, stamp):
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id
        msg.model_id = '10dof'
        msg.sample_index = int(s.index)
        msg.q = s.q7
        msg.q_dot = s.q7_dot
        msg.z_g = np.asarray(s.z_g, dtype=float)
        msg.z_g_dot = np.asarray(s.z_g_dot, dtype=float)
        msg.has_planar = True
        msg.v_x, msg.v_y, msg.yaw_rate = s.x[3:6].tolist()
        msg.a_x, msg.a_y = float(s.ax), float(s.ay)
        msg.steer_angle = float(s.delta_sw / steering_ratio)
        msg.tyre_normal_load = np.asarray(s.fz, dtype=float)
        return msg
    return fill_10dof


def fill_planar_measurement(msg, meas):
    """Mark the lateral/longitudinal accelerations of a 10-DOF measurement valid."""
    if 'accel_lateral' in meas:
        msg.accel_lateral = meas['accel_lateral']
        msg.accel_longitudinal = meas['accel_longitudinal']
        msg.accel_lateral_valid = msg.accel_longitudinal_valid = True
    return msg


def fill_circuit_pressures(msg, pressures):
    """Circuit gauge pressures (2,) [Pa] into SuspensionMeasurement, marked valid."""
    msg.circuit_pressure = [float(v) for v in pressures]
    msg.circuit_pressure_valid = [True, True]
    return msg
