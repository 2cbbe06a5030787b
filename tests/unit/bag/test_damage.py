"""Damaged bags (issue 13, items 9-10): flipped bytes in chunks, broken record frames, cut
files and garbled metadata.yaml, through the reader and every offline bag command.

Every intact chunk must be recovered, the damaged ones reported by time range, and bad
metadata must give a one-line error, never a traceback. The reference for "what an intact
chunk holds" is the undamaged bag, read by the mcap library's own reader.
"""

import json

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from his.bag import BagReader, BagWriter, default_qos
from his.bag.info import bag_summary
from his.cli import main
from his.errors import BagError

N = 300
DT_NS = 1_000_000
TYPE = 'his_msgs/msg/VehicleState'
ENERGY = 'his_msgs/msg/ModeEnergy'


def _defs(helpers):
    d = helpers.his_definitions('VehicleState', 'ModeEnergy')
    return d['VehicleState'], d['ModeEnergy']


@pytest.fixture
def bag(tmp_path, mem, helpers):
    """A bag of N pitch-mode VehicleStates and their ModeEnergy in many small chunks."""
    msgdef, energydef = _defs(helpers)
    store = helpers.make_typestore(msgdef, TYPE)
    estore = helpers.make_typestore(energydef, ENERGY)
    ty, te = store.types, estore.types
    path = tmp_path / 'run'
    with BagWriter(path, chunk_size=4096) as writer:
        writer.add_topic('/his/vehicle_state', TYPE, msgdef,
                         offered_qos_profiles=[default_qos()])
        writer.add_topic('/his/mode_energy', ENERGY, energydef,
                         offered_qos_profiles=[default_qos()])
        for k in range(N):
            X = mem.mode_state('body_pitch', 0.01, phase=0.05 * k)
            header = ty['std_msgs/msg/Header'](
                stamp=ty['builtin_interfaces/msg/Time'](sec=0, nanosec=k * DT_NS),
                frame_id='base_link')
            msg = ty[TYPE](
                header=header, model_id='7dof', sample_index=k, q=X[:7].copy(),
                q_dot=X[7:].copy(), z_g=np.zeros(4), z_g_dot=np.zeros(4), has_planar=False,
                v_x=0.0, v_y=0.0, yaw_rate=0.0, a_x=0.0, a_y=0.0, steer_angle=0.0,
                tyre_normal_load=np.zeros(4))
            writer.write('/his/vehicle_state', k * DT_NS, store.serialize_cdr(msg, TYPE))
            r = mem.compute_one(X, np.zeros(4))
            rec = te[ENERGY](
                header=te['std_msgs/msg/Header'](
                    stamp=te['builtin_interfaces/msg/Time'](sec=0, nanosec=k * DT_NS),
                    frame_id='base_link'),
                model_id='7dof', sample_index=k, kinetic=r.kinetic.copy(),
                potential=r.potential.copy(), energy=r.energy.copy(), ratio=r.ratio.copy(),
                total_energy=float(r.total), dominant_mode=int(r.dominant),
                energy_class=int(r.energy_class), mode_class=np.asarray(r.mode_class,
                                                                        dtype=np.uint8),
                alpha=20.0, beta=1000.0)
            writer.write('/his/mode_energy', k * DT_NS, estore.serialize_cdr(rec, ENERGY))
    return path


def _storage(bag):
    return next(bag.glob('*.mcap'))


def _chunks(storage):
    """Chunks ``(offset, start_ns, end_ns, log times)`` in file order, and all log times,
    by the mcap library's own reader."""
    with open(storage, 'rb') as f:
        indexes = sorted(make_reader(f).get_summary().chunk_indexes,
                         key=lambda c: c.chunk_start_offset)
    with open(storage, 'rb') as f:
        records = [r for r in StreamReader(f, emit_chunks=True).records
                   if isinstance(r, Chunk)]
    assert len(records) == len(indexes)
    out = []
    for ci, chunk in zip(indexes, records, strict=True):
        times = [m.log_time for m in breakup_chunk(chunk) if isinstance(m, Message)]
        out.append((ci.chunk_start_offset, ci.message_start_time, ci.message_end_time, times))
    return out, sorted(t for c in out for t in c[3])


def _flip(storage, offsets):
    data = bytearray(storage.read_bytes())
    for o in offsets:
        data[o] ^= 0x5A
    storage.write_bytes(bytes(data))


def _damage_three_chunks(bag):
    """Six flipped bytes, two in each of three chunks' compressed data (as in item 9)."""
    storage = _storage(bag)
    chunks, times = _chunks(storage)
    assert len(chunks) >= 8, len(chunks)
    picked = [chunks[1], chunks[4], chunks[6]]
    offsets = []
    for off, *_ in picked:
        offsets += [off + 80, off + 120]          # past the chunk header: inside the data
    _flip(storage, offsets)
    lost = [(s, e) for _, s, e, _ in picked]
    expected = sorted(t for c in chunks if c not in picked for t in c[3])
    return lost, expected


@pytest.mark.parametrize('summary', [True, False], ids=['with_summary', 'scanned'])
def test_flipped_bytes_recover_every_intact_chunk(bag, summary):
    lost, expected = _damage_three_chunks(bag)
    if not summary:                                # no footer: the reader must scan
        storage = _storage(bag)
        storage.write_bytes(storage.read_bytes()[:-8])
    reader = BagReader(bag)
    got = [t for _, _, t, _ in reader.messages()]
    assert sorted(got) == expected and got == sorted(got)
    assert [(d.start_ns, d.end_ns) for d in reader.damaged] == lost
    assert reader.truncated and '3 damaged chunks' in reader.truncation_reason
    if summary:                                     # the message indexes tell the loss
        assert sum(d.messages for d in reader.damaged) == 2 * N - len(expected)


def test_bag_info_reports_damaged_chunks_by_time(bag, capsys):
    lost, expected = _damage_three_chunks(bag)
    summary = bag_summary(bag)
    assert [(d['start_ns'], d['end_ns']) for d in summary['damaged']] == lost
    assert summary['truncated']
    assert main(['bag', 'info', str(bag)]) == 0
    out = capsys.readouterr().out
    assert out.count('Damaged chunk:') == 3
    assert 'Truncated:' in out


def test_analyze_and_plot_work_on_the_intact_part(bag, tmp_path, capsys):
    _, expected = _damage_three_chunks(bag)
    assert main(['analyze', str(bag), '--json', '--no-plots']) == 0
    report = json.loads(capsys.readouterr().out)['mem']
    states = sum(1 for _, _, _, _ in BagReader(bag).messages('/his/vehicle_state'))
    assert report['samples'] == states < N
    assert report['truncated'] and 'damaged' in report['truncation_reason']
    assert main(['plot', str(bag), '--out', str(tmp_path / 'figs')]) == 0
    assert any((tmp_path / 'figs').iterdir())


def test_a_definition_that_is_not_utf8_is_a_bag_error_not_a_traceback(bag, capsys):
    """Found by tests/fuzz/test_loaders.py::test_drop_record_bag: a flipped byte in an
    embedded message definition (an MCAP schema record, outside the chunks) made it invalid
    UTF-8, and BagReader raised UnicodeDecodeError at open. The topics are still listed, and
    decoding the damaged type is a BagError naming it."""
    storage = _storage(bag)
    data = storage.read_bytes()
    field = b'uint64 sample_index'
    assert data.count(field) >= 1
    storage.write_bytes(data.replace(field, b'uint64 \xffample_index'))
    reader = BagReader(bag)
    assert sorted(reader.topics) == ['/his/mode_energy', '/his/vehicle_state']
    assert '\ufffd' in reader.topics['/his/vehicle_state'].msgdef
    with pytest.raises(BagError, match='cannot be parsed'):
        next(reader.decoded(['/his/vehicle_state']))
    assert main(['bag', 'info', str(bag)]) == 0
    assert '/his/vehicle_state' in capsys.readouterr().out


def test_broken_record_frame_resumes_at_the_next_chunk(bag):
    """A flipped byte in a chunk's record length breaks the framing of a scanned file: the
    reader searches on for the next intact chunk instead of stopping there."""
    storage = _storage(bag)
    chunks, times = _chunks(storage)
    off, s, e, lost = chunks[3]
    data = bytearray(storage.read_bytes()[:-8])     # scanned (no closing magic)
    data[off + 1 + 5] ^= 0xFF                       # high byte of the u64 record length
    storage.write_bytes(bytes(data))
    reader = BagReader(bag)
    got = sorted(t for _, _, t, _ in reader.messages())
    assert got == sorted(t for c in chunks if c[0] != off for t in c[3])
    assert len(reader.damaged) == 1
    d = reader.damaged[0]
    assert d.offset == off and d.start_ns <= s and d.end_ns >= e   # from the neighbours


def test_truncated_and_damaged_both_reported(bag):
    _damage_three_chunks(bag)
    storage = _storage(bag)
    data = storage.read_bytes()
    storage.write_bytes(data[:len(data) * 3 // 4])
    reader = BagReader(bag)
    list(reader.messages())
    assert reader.truncated
    assert 'damaged' in reader.truncation_reason and 'file ends' in reader.truncation_reason


GARBLED = {
    'binary': b'\x89\xff\xfe\x00\x13metadata\x80\x81',
    'not_yaml': b'rosbag2_bagfile_information: [unclosed\n',
    'not_a_mapping': b'- 1\n- 2\n',
    'file_paths_int': None,        # relative_file_paths: 7 (filled in below)
    'message_count_str': None,
}


def _garble(bag, kind):
    meta = bag / 'metadata.yaml'
    if GARBLED[kind] is not None:
        meta.write_bytes(GARBLED[kind])
        return
    data = yaml.safe_load(meta.read_text())
    info = data['rosbag2_bagfile_information']
    if kind == 'file_paths_int':
        info['relative_file_paths'] = 7
    else:
        info['message_count'] = 'many'
    meta.write_text(yaml.safe_dump(data))


@pytest.mark.parametrize('kind', sorted(GARBLED))
def test_bad_metadata_is_a_clear_error_in_every_bag_command(bag, tmp_path, capsys, kind):
    _garble(bag, kind)
    with pytest.raises(BagError, match='metadata.yaml'):
        BagReader(bag)
    for argv in (['bag', 'info', str(bag)], ['analyze', str(bag), '--no-plots'],
                 ['plot', str(bag), '--out', str(tmp_path / 'f')],
                 ['bag', 'play', str(bag)]):
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, err)
        assert 'metadata.yaml' in err and 'Traceback' not in err, (argv, err)
        assert len(err.strip().splitlines()) == 1, err
    # reindex rewrites the garbled file from the storage file
    assert main(['bag', 'reindex', str(bag)]) == 0
    capsys.readouterr()
    assert BagReader(bag).metadata_status == 'ok'
    assert BagReader(bag).message_count == 2 * N
