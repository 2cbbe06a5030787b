"""The code base keeps to one style (ruff, flake8 rules at 99 columns, single quotes)."""

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_ruff_is_clean():
    ruff = shutil.which('ruff')
    if ruff is None:
        pytest.fail('ruff is not installed: run through `make test`')
    proc = subprocess.run([ruff, 'check', '--no-cache', '.'], cwd=REPO, capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 0, proc.stdout[-5000:]
