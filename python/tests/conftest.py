"""Shared helpers of the pytest suite: the CLI of the same build (ATD_CLI), the source tree
(ATD_SOURCE_DIR), and an exact reader of the CLI's CSV files."""
import os
import subprocess

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("ATD_SOURCE_DIR", os.path.normpath(os.path.join(HERE, "..", "..")))
CLI = os.environ.get("ATD_CLI", os.path.join(SOURCE, "build", "atdrive"))
SANITIZED = os.environ.get("ATD_PYTEST_SANITIZED") == "1"


def scenario_path(name):
    return os.path.join(SOURCE, "scenarios", name)


def run_cli(*args, check=True):
    """Runs the CLI; returns (returncode, stdout, stderr)."""
    p = subprocess.run([CLI, *args], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError("atdrive %s failed (%d): %s" % (" ".join(args), p.returncode,
                                                             p.stderr))
    return p.returncode, p.stdout, p.stderr


def read_csv_exact(path):
    """The CSV as {column: float64 array}: every cell through float(), which reads the
    shortest round-trip text the writer produces back to the same double; an empty cell is
    NaN."""
    with open(path) as f:
        header = f.readline().rstrip("\n").split(",")
        cols = [[] for _ in header]
        for line in f:
            cells = line.rstrip("\n").split(",")
            assert len(cells) == len(header), line
            for c, v in zip(cols, cells):
                c.append(float(v) if v != "" else float("nan"))
    return {h: np.array(c, dtype=np.float64) for h, c in zip(header, cols)}


def same_bits(a, b):
    """Arrays equal bit for bit (NaN equal to NaN, -0 apart from +0)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.fixture
def cli():
    if not os.path.exists(CLI):
        pytest.skip("the atdrive CLI of this build is not at %s (set ATD_CLI)" % CLI)
    return run_cli
