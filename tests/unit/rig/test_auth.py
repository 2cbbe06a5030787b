"""Rig-link key files and HMAC tags (his.rig.auth; docs/rig-udp-protocol.md, "Authentication")."""

import os

import pytest

from his.errors import ConfigError
from his.rig import auth


def test_hmac_is_rfc4231_hmac_sha256():
    """The tag call on the RFC 4231 test vectors (test cases 1 and 2, HMAC-SHA-256)."""
    case1 = auth.LinkKey(b'\x0b' * 20, 0)        # direct: the vectors' keys are not 32 bytes
    assert case1.tag(b'Hi There').hex() == (
        'b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7')
    case2 = auth.LinkKey(b'Jefe', 0)
    assert case2.tag(b'what do ya want for nothing?').hex() == (
        '5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843')
    assert case2.verify(b'what do ya want for nothing?', case2.tag(b'what do ya want for '
                                                                     b'nothing?'))
    assert not case2.verify(b'what do ya want for nothing!', case2.tag(b'what do ya want '
                                                                         b'for nothing?'))


def test_keygen_writes_an_owner_only_file_that_loads(tmp_path):
    path = tmp_path / 'rig.key'
    key = auth.write_key(path)
    assert oct(path.stat().st_mode & 0o777) == '0o600'
    assert len(path.read_text().strip()) == 64
    again = auth.load_key(path)
    assert again.secret == key.secret and again.key_id == key.key_id == auth.key_id_of(
        key.secret)
    assert key.secret.hex() not in repr(again)           # the secret is never printed
    with pytest.raises(auth.AuthError, match='exists already'):
        auth.write_key(path)                              # never overwritten


@pytest.mark.parametrize('mode', [0o640, 0o604, 0o644, 0o660, 0o602, 0o610])
def test_group_or_other_permission_is_refused(tmp_path, mode):
    path = tmp_path / 'rig.key'
    auth.write_key(path)
    os.chmod(path, mode)
    with pytest.raises(auth.AuthError, match=f'mode {mode:04o}.*chmod 600'):
        auth.load_key(path)


@pytest.mark.parametrize('mode', [0o600, 0o400])
def test_owner_only_modes_are_accepted(tmp_path, mode):
    path = tmp_path / 'rig.key'
    auth.write_key(path)
    os.chmod(path, mode)
    assert auth.load_key(path).key_id


def test_missing_key_file_says_how_to_make_one(tmp_path):
    with pytest.raises(auth.AuthError, match='does not exist.*keygen') as err:
        auth.load_key(tmp_path / 'nope.key')
    assert isinstance(err.value, ConfigError)


@pytest.mark.parametrize('text', ['', 'abcd', 'zz' * 32, '00' * 31, '00' * 33, 'not hex at all'])
def test_malformed_key_file_is_refused(tmp_path, text):
    path = tmp_path / 'rig.key'
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, text.encode())
    os.close(fd)
    with pytest.raises(auth.AuthError, match='64 hexadecimal digits'):
        auth.load_key(path)


def test_a_directory_is_not_a_key_file(tmp_path):
    d = tmp_path / 'dir'
    d.mkdir(mode=0o700)
    with pytest.raises(auth.AuthError, match='not a regular file'):
        auth.load_key(d)


def test_cli_keygen_and_check(tmp_path, capsys):
    path = tmp_path / 'k'
    assert auth.main(['keygen', str(path)]) == 0
    kid = auth.load_key(path).key_id
    assert auth.main(['check', str(path)]) == 0
    assert f'0x{kid:08X}' in capsys.readouterr().out
    os.chmod(path, 0o644)
    assert auth.main(['check', str(path)]) == 2
    assert 'chmod 600' in capsys.readouterr().err
