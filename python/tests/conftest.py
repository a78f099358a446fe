"""Fixtures of the Python package's tests: the repository root and the `fjr` binary
(target/release/fjr, or $FJR_BIN_DIR/fjr as scripts/test-all sets it)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "config" / "paper.yaml"


@pytest.fixture(scope="session")
def fjr_bin() -> Path:
    b = Path(os.environ.get("FJR_BIN_DIR", ROOT / "target" / "release")) / "fjr"
    if not b.exists():
        subprocess.run(["cargo", "build", "--release", "-q", "--bin", "fjr"], cwd=ROOT, check=True)
    return b
