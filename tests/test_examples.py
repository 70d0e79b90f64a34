"""The README's main job runs end to end (at a small size)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.slow
def test_monte_carlo_example_runs():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "monte_carlo.py"), "--n", "16"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "16 flights, 16 succeeded" in out.stdout
    assert "sensitivity of the exit point north" in out.stdout
    # wind direction is circular: ranked through the wind's north/east components
    assert "wind_north" in out.stdout or "wind_east" in out.stdout


def test_monte_carlo_example_rejects_bad_n():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "monte_carlo.py"), "--n", "0"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode != 0 and "--n must be at least 1" in out.stderr
