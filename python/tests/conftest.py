"""Shared fixtures: the CLI binary (for comparisons) and small scenarios."""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def sigint_raises_keyboard_interrupt():
    """Ctrl-C tests send SIGINT to this process. A shell starts background jobs with SIGINT
    ignored (CI runs this suite from one), and Python then installs no KeyboardInterrupt
    handler: install the default one for each test, and put back what was there."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def cli_binary() -> Path | None:
    """The `phaseswarm` CLI: $PHASESWARM_BIN, else the workspace's target/release build."""
    env = os.environ.get("PHASESWARM_BIN")
    if env:
        return Path(env)
    p = ROOT / "target" / "release" / "phaseswarm"
    if p.exists():
        return p
    found = shutil.which("phaseswarm")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli() -> Path:
    p = cli_binary()
    if p is None:
        pytest.skip("no phaseswarm CLI binary (cargo build --release -p phaseswarm, or PHASESWARM_BIN)")
    return p


def crowd_toml(n: int = 40, seed: int = 1, method: str = "cbf", duration: float = 20.0) -> str:
    """A random crowd: a square lattice of n robots at spacing 1.0, jittered by ±0.25 m."""
    return f"""
version = 1
name = "crowd"
method = "{method}"
seed = {seed}
duration = {duration}

[field]
min = [0.0, 0.0]
max = [20.0, 20.0]

[robots]
lattice = {{ kind = "square", origin = [5.0, 5.0], count = {n}, columns = 7, spacing = 1.0 }}
jitter = 0.25

[leader]
waypoints = [[5.0, 5.0], [15.0, 15.0]]
cruise_speed = 0.1

[target]
point = [15.0, 15.0]
"""
