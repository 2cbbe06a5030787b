"""Peers read what we write: `his simulate` and `his bag reindex` bags, decoded by Foxglove.

Foxglove's own decoders (@mcap/core 2.2.2, @foxglove/rosmsg 5.0.5 ``parse(text, {ros2:
true})``, @foxglove/rosmsg2-serialization 3.1.0; tests/peers/package-lock.json) decode every
message of every channel; rosbags and mcap-ros2-support read the same bag, and its
metadata.yaml is checked against rosbag2 Jazzy's reader rules (tests/peers/peercheck.py).
The lock-step and real-time stack bags get the same check in test_stack_lockstep.py and
test_realtime_stack.py, on the bags those modules record anyway.
"""

import shutil

import pytest
import yaml
from peercheck import check_bag, foxglove_decode, foxglove_problems, rosbag2_metadata_violations
from stackutil import run_his


@pytest.fixture(scope='module')
def sim_bag(ros_env, tmp_path_factory):
    bag = tmp_path_factory.mktemp('peers') / 'sim'
    proc = run_his(['simulate', 'bump_20kmh', '--duration', '0.5', '--out', str(bag)], ros_env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    return bag


def test_simulate_bag_is_read_by_every_peer(sim_bag):
    assert check_bag(sim_bag) == []


def _rewrite(src, dst, chunk_size=1024 * 1024, schema_text=lambda text: text):
    """Copy an MCAP file record by record, with other chunks or edited schema texts."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    with open(src, 'rb') as f_in, open(dst, 'wb') as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out, chunk_size=chunk_size, compression=CompressionType.NONE)
        writer.start(profile='ros2')
        summary = reader.get_summary()
        ids = {sid: writer.register_schema(s.name, s.encoding,
                                           schema_text(s.data.decode()).encode())
               for sid, s in summary.schemas.items()}
        chans = {cid: writer.register_channel(c.topic, c.message_encoding, ids[c.schema_id],
                                              c.metadata)
                 for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages():
            writer.add_message(chans[channel.id], message.log_time, message.data,
                               message.publish_time)
        writer.finish()


def test_old_section_names_are_caught(sim_bag, tmp_path):
    # the check can fail: the section names his wrote before (MSG: std_msgs/msg/Header)
    # are what Foxglove rejected with "Expected 1 top level type definition"
    dst = tmp_path / 'old_0.mcap'
    _rewrite(next(sim_bag.glob('*.mcap')), dst, schema_text=lambda text: text.replace(
        'MSG: std_msgs/Header', 'MSG: std_msgs/msg/Header'))
    problems = foxglove_problems(foxglove_decode([dst])[str(dst)])
    assert any("top level type definition for 'std_msgs/Header'" in p for p in problems)


def test_reindexed_bag_is_read_by_every_peer(sim_bag, ros_env, tmp_path):
    bag = tmp_path / 'lost'
    shutil.copytree(sim_bag, bag)
    (bag / 'metadata.yaml').unlink()
    (bag / 'sim_0.mcap').rename(bag / 'lost_0.mcap')
    proc = run_his(['bag', 'reindex', str(bag)], ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 2 * 501
    assert check_bag(bag) == []


def test_reindexed_truncated_bag_decodes_up_to_the_cut(sim_bag, ros_env, tmp_path):
    # a killed recording: the file ends mid-way; what is left must still decode
    bag = tmp_path / 'cut'
    shutil.copytree(sim_bag, bag)
    (bag / 'metadata.yaml').unlink()
    _rewrite(bag / 'sim_0.mcap', bag / 'cut_0.mcap', chunk_size=32 * 1024)  # many chunks
    (bag / 'sim_0.mcap').unlink()
    data = (bag / 'cut_0.mcap').read_bytes()
    (bag / 'cut_0.mcap').write_bytes(data[: len(data) * 2 // 3])
    proc = run_his(['bag', 'reindex', str(bag)], ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert rosbag2_metadata_violations(info) == []
    report = foxglove_decode([bag / 'cut_0.mcap'])[str(bag / 'cut_0.mcap')]
    assert foxglove_problems(report, allow_truncated=True) == []
    decoded = sum(ch['decoded'] for ch in report['channels'].values())
    assert 0 < decoded < 2 * 501
