"""Shared fixtures: the repository root and the `saltation` binary the Python results are
compared with (SALTATION_BIN, else target/release/saltation; CI builds it with
`cargo test --release` before the Python step and sets SALTATION_BIN, so there the tests
that need it cannot be skipped)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> Path:
    given = os.environ.get("SALTATION_BIN")
    p = Path(given) if given else ROOT / "target" / "release" / "saltation"
    if not p.is_file():
        if given:
            pytest.fail(f"SALTATION_BIN={given} does not exist")
        pytest.skip("no saltation binary (build it with cargo build --release)")
    return p


def run_cli(cli: Path, *args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    r = subprocess.run([str(cli), *args], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r
