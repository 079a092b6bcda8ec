"""examples/torchrl_sac.py runs end to end on a tiny budget (a subprocess, as a user would run it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "torchrl_sac.py"

pytest.importorskip("torchrl")
pytest.importorskip("metaworld")


def test_torchrl_sac_example_runs_on_a_tiny_budget() -> None:
    out = subprocess.run(
        [sys.executable, "-W", "error::r2wrap.errors.UndiscountedBoundWarning", str(EXAMPLE), "--steps", "300",
         "--eval-episodes", "1"],
        capture_output=True, text=True, timeout=240, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert "demonstration transitions written" in out.stdout
    assert "success rate over 1 episodes" in out.stdout
    assert "Warning" not in out.stderr, out.stderr[-3000:]  # ours, and TorchRL's InitTracker FutureWarning
