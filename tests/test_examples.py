"""Each example runs end to end on a tiny budget (a subprocess, as a user would run it), warning about
none of our defaults (UndiscountedBoundWarning an error) and printing no third-party notice."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

pytest.importorskip("metaworld")


#: Our own warning as an error: an example that leaves γ out of what it builds fails.
STRICT = ["-W", "error::r2wrap.errors.UndiscountedBoundWarning"]


@pytest.mark.parametrize("script", ["sac_r2.py", "td3_r2.py", "td3_demo_mix.py", "custom_loop_r2.py"])
def test_example_runs_on_a_tiny_budget(script: str) -> None:
    out = subprocess.run(
        [sys.executable, *STRICT, str(EXAMPLES / script), "--steps", "300", "--eval-episodes", "1"],
        capture_output=True, text=True, timeout=240, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert "success rate over 1 episodes" in out.stdout
    assert "Warning" not in out.stderr, out.stderr[-3000:]
