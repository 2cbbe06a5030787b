"""his.launch.domain: a ROS_DOMAIN_ID is never handed to two processes at once."""

import subprocess
import sys

from his.launch.domain import claim_domain, release_domain

_CLAIM = ('import sys; from his.launch.domain import claim_domain; '
          'print(claim_domain(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]))')


def _claim_in_child(lo, hi, lock_dir):
    out = subprocess.run([sys.executable, '-c', _CLAIM, str(lo), str(hi), str(lock_dir)],
                         capture_output=True, text=True, timeout=60)
    return out.returncode, out.stdout.strip(), out.stderr


def test_held_ids_are_skipped_by_this_and_other_processes(tmp_path):
    a = claim_domain(40, 43, tmp_path)
    b = claim_domain(40, 43, tmp_path)
    assert a != b and {a, b} <= {40, 41, 42}
    code, out, _ = _claim_in_child(40, 43, tmp_path)
    assert code == 0 and int(out) == ({40, 41, 42} - {a, b}).pop()
    c = claim_domain(40, 43, tmp_path)               # the child exited: its id is free again
    assert c not in (a, b)
    for d in (a, b, c):
        release_domain(d)


def test_a_full_range_is_a_clear_error_and_release_frees(tmp_path):
    a = claim_domain(50, 51, tmp_path)
    code, _, err = _claim_in_child(50, 51, tmp_path)
    assert code != 0 and 'every ROS_DOMAIN_ID in [50, 51) is held' in err
    release_domain(a)
    code, out, _ = _claim_in_child(50, 51, tmp_path)
    assert code == 0 and out == '50'
