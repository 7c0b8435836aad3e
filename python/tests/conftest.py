"""Shared helpers for the asad Python tests."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

# The paper's Tables 3 and 4 (rows sources A..E, columns goals A..E), as in
# the crate's tests/cli.rs.
TABLE3 = [
    [1, 4, 3, 2, 1],
    [1, 1, 4, 3, 2],
    [2, 1, 3, 2, 1],
    [3, 2, 1, 2, 1],
    [4, 3, 2, 1, 1],
]
TABLE4 = [
    ["1", "2", "2", "2", "2"],
    ["1", "2", "1", "1", "1"],
    ["1", "1", "2", "2", "2"],
    ["1", "1", "1", "2", "2"],
    ["1", "1", "1", "1", "2"],
]
LABELS = "ABCDE"


@pytest.fixture
def asad_bin():
    """The asad command-line tool: $ASAD_BIN (set by .ci/run), else one on PATH."""
    path = os.environ.get("ASAD_BIN") or shutil.which("asad")
    if not path:
        pytest.skip("no asad binary: set ASAD_BIN (as .ci/run does) to run the CLI checks")
    return path
