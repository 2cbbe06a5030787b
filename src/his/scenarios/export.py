"""Write an offline scenario run as a bag shaped like a stack recording.

Topics: ``/his/vehicle_state`` (his_msgs/msg/VehicleState, with the planar fields of the
10-DOF car) and ``/his/mode_energy`` (his_msgs/msg/ModeEnergy), one message per sample,
stamped with the simulated time. Messages are CDR-serialized with rosbags from the
``.msg`` definitions found under the ament prefixes (no rclpy), so ``his plot``,
``his demo-report`` and ``his bag info`` read the result like a recorded run.
"""

import numpy as np

from his.bag.msgdefs import full_definition, split_definition
from his.errors import BagError

STATE_TOPIC = '/his/vehicle_state'
ENERGY_TOPIC = '/his/mode_energy'
STATE_TYPE = 'his_msgs/msg/VehicleState'
ENERGY_TYPE = 'his_msgs/msg/ModeEnergy'


def typestore(msgtypes):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    types, defs = {}, {}
    for msgtype in msgtypes:
        text = full_definition(msgtype)
        defs[msgtype] = text
        for name, part in split_definition(msgtype, text).items():
            if name not in types:
                types.update(get_types_from_msg(part, name))
    store.register(types)
    return store, defs


def _row(arr, k, dtype=np.float64):
    return np.ascontiguousarray(arr[k], dtype=dtype)


def write_run_bag(run, path, overwrite=False):
    """Write a :class:`his.scenarios.ScenarioRun` as a bag directory.

    Parameters
    ----------
    run : ScenarioRun
    path : path-like
        Bag directory to create.
    overwrite : bool
        Replace an existing bag.

    Returns
    -------
    int
        Messages written.
    """
    from his.bag import BagWriter, default_qos
    from his.bag.msgdefs import type_description_hash
    try:
        store, defs = typestore((STATE_TYPE, ENERGY_TYPE))
    except ImportError as exc:
        raise BagError(f'writing a bag offline needs rosbags: {exc}') from None
    T = store.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    State, Energy = T[STATE_TYPE], T[ENERGY_TYPE]
    traj, mem = run.trajectory, run.mem
    n = len(traj.t)
    planar = run.model == '10dof'
    zeros4 = np.zeros(4)
    model_id = run.model
    sc = run.scenario
    count = 0
    with BagWriter(path, overwrite=overwrite, time_base='simulation') as writer:
        for topic, msgtype in ((STATE_TOPIC, STATE_TYPE), (ENERGY_TOPIC, ENERGY_TYPE)):
            writer.add_topic(topic, msgtype, defs[msgtype],
                             offered_qos_profiles=[default_qos(depth=1000,
                                                               durability='transient_local')],
                             type_hash=type_description_hash(msgtype))
        for k in range(n):
            ns = int(round(traj.t[k] * 1e9))
            header = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                            frame_id='base_link')
            if planar:
                extra = dict(has_planar=True, v_x=float(traj.vx[k]), v_y=float(traj.vy[k]),
                             yaw_rate=float(traj.yaw_rate[k]), a_x=float(traj.ax[k]),
                             a_y=float(traj.ay[k]),
                             steer_angle=float(traj.delta_sw[k] / run.steering_ratio),
                             tyre_normal_load=_row(traj.fz, k))
            else:
                extra = dict(has_planar=False, v_x=0.0, v_y=0.0, yaw_rate=0.0, a_x=0.0,
                             a_y=0.0, steer_angle=0.0, tyre_normal_load=zeros4)
            state = State(header=header, model_id=model_id, sample_index=k,
                          q=_row(traj.q7, k), q_dot=_row(traj.q7_dot, k),
                          z_g=_row(traj.z_g, k), z_g_dot=_row(traj.z_g_dot, k), **extra)
            writer.write(STATE_TOPIC, ns, store.serialize_cdr(state, STATE_TYPE))
            energy = Energy(
                header=header, model_id=model_id, sample_index=k,
                kinetic=_row(mem.kinetic, k), potential=_row(mem.potential, k),
                energy=_row(mem.energy, k), ratio=_row(mem.ratio, k),
                total_energy=float(mem.total[k]),
                dominant_mode=int(mem.dominant[k]), energy_class=int(mem.energy_class[k]),
                mode_class=_row(mem.mode_class, k, np.uint8), alpha=sc.mem['alpha_J'],
                beta=sc.mem['beta_J'])
            writer.write(ENERGY_TOPIC, ns, store.serialize_cdr(energy, ENERGY_TYPE))
            count += 2
    return count
