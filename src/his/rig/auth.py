"""Authentication of the rig link: the shared key, its file, and HMAC-SHA256 tags.

Every datagram of protocol 3.0 (docs/rig-udp-protocol.md) ends in a 32-byte
HMAC-SHA256 tag (RFC 2104, FIPS 198-1; Python's :mod:`hmac`) over every byte before it,
made with a 256-bit key that the bridge and the rig PC share. The key lives in a key
file: 64 hexadecimal digits (32 bytes) on one line, readable by its owner only
(mode 0600 or 0400), like an SSH private key. :func:`load_key` refuses anything else
with an :class:`AuthError` that says what to do.

    python -m his.rig.auth keygen /etc/his/rig.key     # a new random key, mode 0600
    python -m his.rig.auth check /etc/his/rig.key      # permissions, format, key id

The key id (u32 in the header) is the first four bytes of HMAC-SHA256(key,
``b'his-rig-key-id'``): it names the key without revealing it, so a receiver holding
another key reports "the peer uses key 0x..., this side 0x..." instead of only
counting bad tags.
"""

import argparse
import hashlib
import hmac
import os
import secrets
import stat
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

from his.errors import ConfigError

KEY_BYTES = 32          # 256-bit key (the HMAC-SHA256 block is 64 B; RFC 2104 wants >= 32 B)
TAG_BYTES = 32          # HMAC-SHA256 output, not truncated
_KEY_ID_LABEL = b'his-rig-key-id'


class AuthError(ConfigError):
    """A key file is missing, unreadable, malformed or readable by others."""


@dataclass(frozen=True)
class LinkKey:
    """A rig-link key.

    Attributes
    ----------
    secret : bytes
        The 32-byte key (never logged).
    key_id : int
        u32 key id (see the module docstring).
    source : str
        Where it came from (a path, or ``'<memory>'``), for messages.
    """

    secret: bytes
    key_id: int
    source: str = '<memory>'

    def __repr__(self):         # never print the secret
        return f'LinkKey(key_id=0x{self.key_id:08X}, source={self.source!r})'

    @classmethod
    def from_bytes(cls, secret, source='<memory>'):
        secret = bytes(secret)
        if len(secret) != KEY_BYTES:
            raise AuthError(f'{source}: a rig-link key is {KEY_BYTES} bytes, got {len(secret)}')
        return cls(secret, key_id_of(secret), source)

    def tag(self, data):
        """HMAC-SHA256 of ``data`` (bytes) -> 32 bytes."""
        return hmac.new(self.secret, data, hashlib.sha256).digest()

    def verify(self, data, tag):
        """True when ``tag`` is the HMAC of ``data`` (constant-time comparison)."""
        return hmac.compare_digest(self.tag(data), bytes(tag))


def key_id_of(secret):
    """u32 key id of a key (first 4 bytes, little-endian, of HMAC(key, label))."""
    return struct.unpack('<I', hmac.new(secret, _KEY_ID_LABEL, hashlib.sha256).digest()[:4])[0]


def check_permissions(path):
    """Raise :class:`AuthError` unless ``path`` is a regular file its owner alone can read.

    Group or other permission bits of any kind (read, write or execute) are refused: a key
    that another account can read or replace authenticates nothing.
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise AuthError(f'rig-link key file {str(path)!r} does not exist; create one with '
                        f'`python -m his.rig.auth keygen {path}` and copy it to the rig PC '
                        f'(docs/rig-udp-protocol.md, "Authentication")') from None
    except OSError as exc:
        raise AuthError(f'rig-link key file {str(path)!r}: cannot stat: {exc}') from None
    if not stat.S_ISREG(st.st_mode):
        raise AuthError(f'rig-link key file {str(path)!r} is not a regular file')
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise AuthError(f'rig-link key file {str(path)!r} has mode {mode:04o}: it must not be '
                        f'accessible by group or others; run `chmod 600 {path}`')
    return st


def load_key(path):
    """Read a key file (64 hex digits) after :func:`check_permissions`.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    LinkKey

    Raises
    ------
    AuthError
        Missing file, wrong permissions, unreadable, not 64 hex digits.
    """
    path = Path(path)
    check_permissions(path)
    try:
        text = path.read_text(encoding='ascii').strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise AuthError(f'rig-link key file {str(path)!r}: cannot read: {exc}') from None
    try:
        secret = bytes.fromhex(text)
    except ValueError:
        secret = b''
    if len(secret) != KEY_BYTES:
        raise AuthError(f'rig-link key file {str(path)!r}: expected {2 * KEY_BYTES} hexadecimal '
                        f'digits ({KEY_BYTES} bytes) on one line, got {len(text)} characters')
    return LinkKey(secret, key_id_of(secret), str(path))


def write_key(path, secret=None):
    """Create a key file with a new random key (or ``secret``), mode 0600; never overwrite.

    Returns the :class:`LinkKey`.
    """
    secret = secrets.token_bytes(KEY_BYTES) if secret is None else bytes(secret)
    key = LinkKey.from_bytes(secret, str(path))
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise AuthError(f'rig-link key file {str(path)!r} exists already; not overwritten') \
            from None
    with os.fdopen(fd, 'w') as fh:
        fh.write(secret.hex() + '\n')
    os.chmod(path, 0o600)            # whatever the umask
    return key


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m his.rig.auth',
                                 description='rig-link key files (HMAC-SHA256)')
    sub = ap.add_subparsers(dest='cmd', required=True)
    sub.add_parser('keygen', help='write a new random key (mode 0600)').add_argument('path')
    sub.add_parser('check', help='check a key file and print its key id').add_argument('path')
    args = ap.parse_args(argv)
    try:
        key = write_key(args.path) if args.cmd == 'keygen' else load_key(args.path)
    except AuthError as exc:
        print(f'his.rig.auth: error: {exc}', file=sys.stderr)
        return 2
    print(f'{args.path}: key id 0x{key.key_id:08X}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
