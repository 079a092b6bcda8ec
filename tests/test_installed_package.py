"""r2wrap as a new user gets it: the built wheels installed into a fresh virtualenv, used from an empty folder.

Slow (``make check-install``, a few minutes): builds r2wrap's and r2wrap-datasets' sdists and wheels
(``python -m build``, the wheels built from the sdists), checks them with ``twine check --strict``,
installs them non-editable into a new virtualenv (torch's CPU build first, as every set-up path
does), and runs, from a temporary folder outside the clone with no dataset variable set and an
empty home: the README's SB3 quick start, ``r2wrap datasets list``, a dataset loaded and converted,
a 300-step ``r2wrap train`` and the pytest plugin's fixtures. Last, without r2wrap-datasets, a
shipped dataset's error says how to install it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from r2wrap.datasets import SHIPPED

pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]

ROOT = Path(__file__).resolve().parents[1]
BUTTON = "r2wrap/metaworld-button-press-v3/expert-v0"
REACH = "r2wrap/metaworld-reach-v3/expert-v0"


def _run(args: list[str], *, cwd: Path, env: dict[str, str], timeout: int = 900) -> str:
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"{' '.join(map(str, args))} exited {proc.returncode}:\n{out[-4000:]}"
    return out


def _base_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    for var in ("MINARI_DATASETS_PATH", "R2WRAP_DATASETS_PATH"):
        env.pop(var, None)
    return env


def readme_block(heading: str) -> str:
    """The first ```python block under ``heading`` in README.md."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index(f"\n{heading}\n") :]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python block under {heading!r}"
    return match.group(1)


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    for project in (ROOT, ROOT / "datasets"):
        _run([sys.executable, "-m", "build", "--outdir", str(out), str(project)], cwd=ROOT, env=_base_env())
    return out


@pytest.fixture(scope="module")
def venv(dist: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("venv")
    env = _base_env()
    _run([sys.executable, "-m", "venv", str(path)], cwd=path, env=env)
    pip = [str(path / "bin" / "python"), "-m", "pip", "install", "-q", "--no-compile"]
    _run([*pip, "torch==2.13.0"], cwd=path, env=env)  # the CPU build first, so nothing pulls a CUDA one
    (wheel,) = dist.glob("r2wrap-*.whl")
    _run([*pip, "--find-links", str(dist), f"{wheel}[sb3,metaworld,datasets]", "pytest"], cwd=path, env=env)
    return path


@pytest.fixture(scope="module")
def user(venv: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """An empty folder outside the clone, and the environment of a shell with the venv activated."""
    cwd = tmp_path_factory.mktemp("empty")
    assert not cwd.resolve().is_relative_to(ROOT)
    home = tmp_path_factory.mktemp("home")  # no ~/.minari/datasets to fall back on
    env = {**_base_env(), "HOME": str(home), "VIRTUAL_ENV": str(venv), "PATH": f"{venv / 'bin'}:{os.environ['PATH']}"}
    return cwd, env


def _site_packages(venv: Path) -> Path:
    (site,) = venv.glob("lib/python3*/site-packages")
    return site


def test_the_distributions_pass_twine_and_the_main_wheel_stays_small(dist: Path) -> None:
    pytest.importorskip("twine")
    files = sorted(dist.iterdir())
    assert {f.name.split("-")[0] for f in files} == {"r2wrap", "r2wrap_datasets"} and len(files) == 4
    out = _run([sys.executable, "-m", "twine", "check", "--strict", *map(str, files)], cwd=dist, env=_base_env())
    assert out.count("PASSED") == 4
    (main_wheel,) = dist.glob("r2wrap-*.whl")
    (data_wheel,) = dist.glob("r2wrap_datasets-*.whl")
    assert main_wheel.stat().st_size < 2_000_000
    assert not [n for n in zipfile.ZipFile(main_wheel).namelist() if n.endswith(".hdf5")]
    names = set(zipfile.ZipFile(data_wheel).namelist())
    assert "r2wrap_datasets/minari/SHA256SUMS" in names
    for ds_id in SHIPPED:
        assert f"r2wrap_datasets/minari/{ds_id}/data/main_data.hdf5" in names


def test_version_agrees_with_the_wheel(dist: Path, venv: Path, user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    (wheel,) = dist.glob("r2wrap-*.whl")
    version = wheel.name.split("-")[1]
    code = "import importlib.metadata as m, r2wrap; print(r2wrap.__file__, r2wrap.__version__, m.version('r2wrap'))"
    where, *versions = _run(["python", "-c", code], cwd=cwd, env=env).split()
    assert Path(where).is_relative_to(_site_packages(venv))  # the installed copy, not the clone
    assert versions == [version, version]
    assert _run(["r2wrap", "--version"], cwd=cwd, env=env).strip() == f"r2wrap {version}"


def test_readme_sb3_quick_start(user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    code = readme_block("## Quick start: SB3 with the callback")
    assert "gamma=0.95" in code and 'r2wrap.datasets.load("r2wrap/metaworld-button-press-v3/expert-v0")' in code
    (cwd / "quick_start.py").write_text(code)
    out = _run(["python", "quick_start.py"], cwd=cwd, env=env)
    assert "BonusSchedule" in out


def test_datasets_list_finds_every_shipped_dataset_installed(venv: Path, user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    out = _run(["r2wrap", "datasets", "list"], cwd=cwd, env=env)
    root = _site_packages(venv) / "r2wrap_datasets" / "minari"
    for ds_id in SHIPPED:
        assert f"{ds_id}  {root / ds_id}" in out
    assert "not found" not in out and "source tree" not in out
    assert f"r2wrap-datasets: {root}" in out


def test_load_convert_and_verify_an_installed_dataset(venv: Path, user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    code = (
        "import r2wrap\n"
        f"ds = r2wrap.datasets.load({REACH!r})\n"
        "t = r2wrap.datasets.to_transitions(ds, horizon=5, gamma=0.95)\n"
        "print(len(t), round(float(t.rewards[t.steps_to_end == 1][0]), 2), ds.storage.data_path)\n"
    )
    n, bonus, path = _run(["python", "-c", code], cwd=cwd, env=env).split()[-3:]
    assert (n, bonus) == ("4960", "17.1")
    assert Path(path).is_relative_to(_site_packages(venv) / "r2wrap_datasets")
    out = _run(["r2wrap", "datasets", "verify", REACH], cwd=cwd, env=env)
    assert "ok    sha256 main_data.hdf5: matches SHA256SUMS" in out and f"{REACH}: verified" in out


def test_train_300_steps_from_the_shipped_demos(user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    args = ["r2wrap", "train", "metaworld/button-press-v3", "--method", "r2", "--demos", BUTTON, "--steps", "300"]
    out = _run(args, cwd=cwd, env=env, timeout=1200)
    assert "final success rate" in out
    assert list((cwd / "runs").rglob("summary.json"))


def test_pytest_plugin_fixtures(user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    (cwd / "test_with_r2wrap_fixtures.py").write_text(
        "def test_fixtures(r2_tagged_env, r2_tagged_vec_env, r2_minari_path):\n"
        "    assert r2_tagged_env(success_at=2).reset(seed=0)[0].tolist() == [0, 0, 0] and r2_minari_path.is_dir()\n"
        "    assert r2_tagged_vec_env(n_envs=2).num_envs == 2\n"
    )
    out = _run(
        ["python", "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_with_r2wrap_fixtures.py"], cwd=cwd, env=env
    )
    assert "1 passed" in out


def test_without_the_datasets_the_error_says_how_to_install_them(venv: Path, user: tuple[Path, dict[str, str]]) -> None:
    cwd, env = user
    _run(["python", "-m", "pip", "uninstall", "-y", "-q", "r2wrap-datasets"], cwd=cwd, env=env)
    proc = subprocess.run(["r2wrap", "datasets", "show", REACH], cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 2
    err = proc.stderr
    assert f"dataset {REACH!r} ships with r2wrap but is not installed" in err and "unknown" not in err
    assert 'pip install "r2wrap[datasets]"' in err and "`r2wrap datasets build metaworld/reach-v3`" in err
    out = _run(["r2wrap", "datasets", "list"], cwd=cwd, env=env)
    assert f'{len(SHIPPED)} shipped dataset(s) not found: pip install "r2wrap[datasets]"' in out
