"""Fixtures of the package's tests: the repository, the `stiction` command line built from the
same sources (what the package's results are checked against), small scenarios."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: A small scenario: the low-speed stick-slip case, 0.2 s, structures A and C only. A sweep of a
#: thousand points of it takes a few seconds.
SMALL = """
name = "small low-speed"
description = "the low-speed case, short, two structures"
duration = 0.2

[drive]
tm = 0.1
tb = 1.0
tei = 0.0005
sample_time = 0.002

[friction]
model = "stribeck"
static = 0.1
coulomb = 0.07
viscous = 0.01
stribeck_speed = 0.001

[reference]
mode = "speed"
shape = "step"
amplitude = 0.001

[[structure]]
name = "A"
kind = "standard"

[[structure]]
name = "C"
kind = "disturbance-observer"
"""


def _find_cli():
    env = os.environ.get("STICTION_BIN")
    if env:
        return Path(env)
    found = [
        ROOT / "target" / profile / "stiction"
        for profile in ("test-fast", "release", "debug")
        if (ROOT / "target" / profile / "stiction").is_file()
    ]
    if not found:
        return None
    return max(found, key=lambda p: p.stat().st_mtime)


@pytest.fixture(scope="session")
def cli():
    """Runs the `stiction` command line built from this repository: `cli(*args)` ->
    CompletedProcess (text)."""
    exe = _find_cli()
    if exe is None:
        pytest.fail(
            "no stiction binary: build it (cargo build --release -p stiction) or set STICTION_BIN"
        )

    def run(*args, check=True):
        p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"stiction {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture()
def small_file(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def read_csv_exact(path):
    """A CSV of numbers as {column: numpy array}, each cell read by Python's float() (exact
    for shortest round-trip digits); an empty cell is NaN, a cell that is not a number is kept
    as text."""
    import csv

    import numpy as np

    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(head):
        cells = [r[j] for r in body]
        try:
            out[name] = np.array([float(c) if c != "" else np.nan for c in cells])
        except ValueError:
            out[name] = cells
    return out
