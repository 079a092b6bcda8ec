"""The pytest plugin reaches a user's own project through the ``pytest11`` entry point alone."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_readme_example_passes_in_a_fresh_project(tmp_path: Path) -> None:
    # A folder with no conftest.py and nothing of r2wrap's: only the installed package and its plugin.
    shutil.copy(HERE / "test_readme_example.py", tmp_path / "test_mine.py")
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_mine.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 passed" in result.stdout


def test_plugin_is_registered() -> None:
    from importlib.metadata import entry_points

    (plugin,) = [e for e in entry_points(group="pytest11") if e.name == "r2wrap"]
    assert plugin.value == "r2wrap.testing.plugin"


def test_readme_holds_the_example_verbatim() -> None:
    import pytest

    readme = (HERE.parent / "README.md").read_text(encoding="utf-8")
    if "from r2wrap.testing import assert_relabelled, check_env" not in readme:
        pytest.skip("the README has no testing section yet")
    lines = (HERE / "test_readme_example.py").read_text(encoding="utf-8").splitlines()
    example = "\n".join(
        lines[1 : lines.index("# --- end of the README example. `MyEnv` stands for the reader's own env: ---")]
    )
    assert example.strip() in readme
