"""Small C kernels compiled on first use: the build and cache shared by :mod:`his.models`
and :mod:`his.nn`.

A source is compiled with the system C compiler (``$CC``, default ``cc``; ``-O3 -fPIC
-shared -lm``) into a per-user cache (``$XDG_CACHE_HOME/his`` or ``~/.cache/his``), named by
the hash of the source, and loaded with :mod:`ctypes`. Each kernel has a numpy reference
that it must agree with to round-off; ``HIS_NO_C_KERNEL=1`` selects the references.
"""

import ctypes
import hashlib
import os
import subprocess
import tempfile
import warnings
from pathlib import Path


def disabled():
    """True when ``HIS_NO_C_KERNEL`` asks for the numpy references."""
    return os.environ.get('HIS_NO_C_KERNEL', '') in ('1', 'true', 'yes')


def cache_dir():
    """Folder of the compiled kernels."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'his'


def compile_shared(name, source):
    """The shared library built from C ``source`` (cached), as a :class:`ctypes.CDLL`.

    Raises
    ------
    OSError, subprocess.SubprocessError
        No compiler, a compile error, or a library that does not load.
    """
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    so = folder / f'{name}_{digest}.so'
    if not so.exists():
        cc = os.environ.get('CC', 'cc')
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / f'{name}.c'
            src.write_text(source)
            out = Path(tmp) / f'{name}.so'
            subprocess.run([cc, '-O3', '-fPIC', '-shared', '-o', str(out), str(src), '-lm'],
                           check=True, capture_output=True, timeout=120)
            tmp_so = folder / f'.{so.name}.{os.getpid()}'
            tmp_so.write_bytes(out.read_bytes())
            os.replace(tmp_so, so)                   # atomic: parallel builders are safe
    return ctypes.CDLL(str(so))


_LOADED = {}


def load(name, source, declare, what, fallback):
    """The library built from ``source``, its signatures set by ``declare(lib)``, once per
    process; None when ``HIS_NO_C_KERNEL`` asks for the references or the build fails
    (then a RuntimeWarning says "<what> C kernel unavailable (...); using <fallback>")."""
    if name in _LOADED:
        return _LOADED[name]
    lib = None
    if not disabled():
        try:
            lib = compile_shared(name, source)
            declare(lib)
        except (OSError, subprocess.SubprocessError) as exc:
            warnings.warn(f'{what} C kernel unavailable ({exc}); using {fallback}',
                          RuntimeWarning, stacklevel=3)
            lib = None
    _LOADED[name] = lib
    return lib


def ptr(arr):
    """ctypes double pointer to a C-contiguous float64 array."""
    return arr.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
