"""his.netbed.split without the bed: the DDS environment of a host, and arrival times.

The bed itself (network namespaces, root) is exercised by tests/integration/multihost/.
"""

import pytest

from his.bag import BagWriter, default_qos
from his.netbed.bed import UDP_ONLY_ENV
from his.netbed.split import PROFILE, arrivals, dds_env

MSGDEF = 'uint64 sample_index\n'


def test_multicast_environment_uses_the_profile_and_the_subnet():
    base = {'ROS_STATIC_PEERS': 'x', 'FASTDDS_BUILTIN_TRANSPORTS': 'SHM', 'KEEP': '1'}
    env = dds_env(base, 123)
    assert env['ROS_DOMAIN_ID'] == '123'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(PROFILE) and PROFILE.is_file()
    assert 'ROS_STATIC_PEERS' not in env and 'FASTDDS_BUILTIN_TRANSPORTS' not in env
    assert env['KEEP'] == '1' and base['ROS_STATIC_PEERS'] == 'x'    # base untouched


def test_static_environment_lists_the_peers_and_stays_off_multicast():
    env = dds_env({}, 7, 'static', peers=('10.18.0.1', '10.18.0.2'), profile=False)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['ROS_STATIC_PEERS'] == '10.18.0.1;10.18.0.2'
    assert all(env[k] == v for k, v in UDP_ONLY_ENV.items())
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env


def test_server_environment_names_the_servers_and_drops_other_discovery():
    base = {'ROS_STATIC_PEERS': 'x', 'ROS_DISCOVERY_SERVER': 'old:1'}
    env = dds_env(base, 9, 'server', peers=('10.18.0.2:11811',))
    assert env['ROS_DISCOVERY_SERVER'] == '10.18.0.2:11811'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'   # rmw leaves Fast DDS be
    assert env['ROS_SUPER_CLIENT'] == 'TRUE'       # the whole graph (the plant's start check)
    assert 'ROS_STATIC_PEERS' not in env
    other = dds_env({**base, 'ROS_SUPER_CLIENT': 'TRUE'}, 9)
    assert 'ROS_DISCOVERY_SERVER' not in other and 'ROS_SUPER_CLIENT' not in other
    with pytest.raises(ValueError, match='ADDRESS:PORT'):
        dds_env({}, 9, 'server')


def test_unknown_discovery_is_refused():
    with pytest.raises(ValueError, match='multicast, static or server'):
        dds_env({}, 1, 'broadcast')


def test_arrivals_are_the_log_times_in_seconds_with_their_sample_index(tmp_path):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(MSGDEF, 'demo_msgs/msg/Idx'))
    cls = store.types['demo_msgs/msg/Idx']
    log_ns = [5_000_000_000, 5_001_500_000, 5_003_000_000]
    with BagWriter(tmp_path / 'bag') as writer:
        for topic in ('/a', '/b'):
            writer.add_topic(topic, 'demo_msgs/msg/Idx', MSGDEF,
                             offered_qos_profiles=[default_qos()])
        for k, t in enumerate(log_ns):
            writer.write('/a', t, store.serialize_cdr(cls(sample_index=10 + k),
                                                      'demo_msgs/msg/Idx'))
            writer.write('/b', t + 1, store.serialize_cdr(cls(sample_index=99),
                                                          'demo_msgs/msg/Idx'))
    got = arrivals(tmp_path / 'bag', '/a')
    assert [i for _, i in got] == [10, 11, 12]                  # only /a, in order
    assert [t for t, _ in got] == pytest.approx([t * 1e-9 for t in log_ns], abs=1e-12)
