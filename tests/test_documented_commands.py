"""The commands the README and ``r2wrap train --help`` tell a user to run work on a tiny budget and warn
about none of our own defaults (an UndiscountedBoundWarning would mean a command left γ out)."""

from __future__ import annotations

import re
import shlex
import warnings
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("metaworld")

from r2wrap.cli.main import main
from r2wrap.cli.train import EPILOG
from r2wrap.errors import UndiscountedBoundWarning

ROOT = Path(__file__).resolve().parents[1]
SHRINK = ["--eval-every", "40", "--eval-episodes", "1", "--checkpoint-every", "0", "--no-progress"]
SHRINK += ["--set", "learning_starts=20", "--set", "buffer_size=500", "--set", "net_arch=[8]", "--set", "batch_size=8"]


def _commands(text: str, prefix: str) -> list[str]:
    """The lines of ``text`` that start with ``prefix`` (after indentation), backslash continuations joined."""
    joined = re.sub(r"\\\n\s*", " ", text)
    return [line.strip() for line in joined.splitlines() if line.strip().startswith(prefix)]


def _readme_blocks() -> str:
    return "\n".join(re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S))


def _train_commands() -> list[str]:
    found = _commands(EPILOG, "r2wrap train ") + _commands(_readme_blocks(), "r2wrap train ")
    out: list[str] = []
    for cmd in found:
        cmd = cmd.split("  (")[0]  # the help's trailing remarks
        if "--resume" in cmd or "my_package" in cmd:
            continue  # a folder or a package only the user has
        small = re.sub(r"--steps \d+", "", cmd).strip()
        if small not in out:
            out.append(small)
    return out


def _available(argv: list[str]) -> bool:
    from r2wrap.datasets.location import dataset_dir

    return "--demos" not in argv or dataset_dir(argv[argv.index("--demos") + 1]) is not None


TRAIN = _train_commands()


def test_the_commands_are_found() -> None:
    readme_train = _commands(_readme_blocks(), "r2wrap train metaworld/button-press-v3 --method r2 ")
    assert readme_train and readme_train[0].split("--steps ")[0] in " ".join(TRAIN) + " "
    assert any("--recipe paper" in c for c in TRAIN)


@pytest.mark.parametrize("command", TRAIN)
def test_documented_train_command_runs_without_a_warning_about_our_defaults(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = shlex.split(command)[1:]
    if not _available(argv):
        pytest.skip(f"its dataset is built, not shipped: {command}")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        code = main([*argv, "--steps", "40", "--run-dir", str(tmp_path / "run"), *SHRINK])
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    assert "final success rate" in out.out and "Warning" not in out.err, out.err[-2000:]


@pytest.mark.parametrize("extra", [[], ["--expert"]])
def test_check_of_a_task_warns_about_no_default(extra: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["check", "metaworld/reach-v3", "--episodes", "1", *extra]) == 0
    assert "ready for R²" in capsys.readouterr().out
    # neither ours (γ left out) nor Meta-World's scripted expert's "Constant(s) may be too high"
    assert [str(w.message) for w in caught if not issubclass(w.category, DeprecationWarning)] == []


def test_check_of_a_fetch_task_prints_no_third_party_notice(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("gymnasium_robotics")
    import subprocess
    import sys

    argv = [sys.executable, "-m", "r2wrap.cli.main", "check", "robotics/FetchReach-v4", "--episodes", "1"]
    out = subprocess.run(argv, capture_output=True, text=True, timeout=240, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Adroit" not in out.stderr and "Warning" not in out.stderr, out.stderr[-2000:]


def test_benchmark_env_loops_pass_gamma() -> None:
    from tests._scripts import load_script

    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        assert len(load_script("studies/zeta-window/zeta_window.py").random_outcomes(1, 0)) == 1
        pytest.importorskip("pybullet")
        wins, _, failed = load_script("datasets/pybullet_experts.py").run("pybullet/reach-target-v0", 1, 0.0)
        assert wins + len(failed) == 1
