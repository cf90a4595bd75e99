"""Shared fixtures of the Python tests: the CLI binary (DECLASH_CLI, else build/declash) and the
test structures (../shared/data, as the CLI tests use)."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"


def skip_unless_ci(reason):
    """Skip a test whose data or binary is absent, except in CI (CI=true), where it must be
    there: a skip would let CI pass without testing anything, so the test fails instead."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"needed in CI, but absent: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def cli():
    path = pathlib.Path(os.environ.get("DECLASH_CLI", ROOT / "build" / "declash"))
    if not path.exists():
        skip_unless_ci(f"the declash binary {path} is not built")
    return str(path)


@pytest.fixture(scope="session")
def crowded_pdb(tmp_path_factory):
    """4 BPTI copies on a 24 Å lattice, interpenetrating (tests/cli/make_crowded_copies.py)."""
    bpti = DATA / "openmm_bpti.pdb"
    if not bpti.exists():
        skip_unless_ci(f"{bpti} is absent")
    out = tmp_path_factory.mktemp("crowded") / "crowded.pdb"
    subprocess.run([sys.executable, str(ROOT / "tests" / "cli" / "make_crowded_copies.py"), str(bpti), str(out),
                    "--copies", "4", "--spacing", "24", "--seed", "1"], check=True, capture_output=True)
    return out
