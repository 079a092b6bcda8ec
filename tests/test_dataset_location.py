"""Where datasets are found: the search order, the installed ``r2wrap-datasets`` package, and the not-found error."""

from __future__ import annotations

import importlib
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from r2wrap.cli.main import main
from r2wrap.datasets import SHIPPED, load
from r2wrap.datasets import location as loc
from r2wrap.errors import CorruptDatasetError, InvalidParameterError
from tests.test_dataset_digest import _flip_observation_bytes

REACH = "r2wrap/metaworld-reach-v3/expert-v0"
_INSTALLED_ROOT = loc.installed_root  # the real lookup, before any test replaces it


def _stub_dataset(root: Path, ds_id: str = REACH) -> Path:
    # dataset_dir only asks for data/metadata.json: enough to see which root wins.
    meta = root / ds_id / "data" / "metadata.json"
    meta.parent.mkdir(parents=True)
    meta.write_text("{}")
    return root / ds_id


@pytest.fixture
def clean_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """No dataset variable, an empty home, and no installed r2wrap-datasets unless a test installs one."""
    for var in ("MINARI_DATASETS_PATH", "R2WRAP_DATASETS_PATH"):
        monkeypatch.delenv(var, raising=False)
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setattr(loc, "installed_root", lambda: None)
    return home


@pytest.fixture
def outside_clone(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """r2wrap as a wheel sees it: no source tree beside the package."""
    monkeypatch.setattr(loc, "_CLONE", tmp_path / "site-packages")


@pytest.fixture
def installed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A real ``r2wrap_datasets`` package on sys.path (found through importlib.resources); yields its Minari root."""
    site = tmp_path / "site"
    package = site / loc.DATA_PACKAGE
    (package / loc.DATA_FOLDER).mkdir(parents=True)
    (package / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(loc, "installed_root", _INSTALLED_ROOT)
    sys.modules.pop(loc.DATA_PACKAGE, None)
    importlib.invalidate_caches()
    yield package / loc.DATA_FOLDER
    sys.modules.pop(loc.DATA_PACKAGE, None)


def test_installed_root_is_found_through_importlib_resources(clean_env: Path, installed: Path) -> None:
    assert loc.installed_root() == installed
    names = [(x.name, x.path) for x in loc.search_locations() if x.searched]
    assert (loc.DATA_DISTRIBUTION, installed) in names


def test_search_order_with_every_place_present(
    clean_env: Path, installed: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari_path, r2_path = tmp_path / "minari-path", tmp_path / "r2-path"
    minari_path.mkdir()
    r2_path.mkdir()
    home_default = clean_env / ".minari" / "datasets"
    home_default.mkdir(parents=True)
    monkeypatch.setenv("R2WRAP_DATASETS_PATH", str(r2_path))
    # Without MINARI_DATASETS_PATH: R2WRAP_DATASETS_PATH, the source tree, the installed data, ~/.minari.
    assert loc.search_roots() == [r2_path, loc.REPO_DATASETS, installed, home_default]
    # MINARI_DATASETS_PATH goes first and takes the place of Minari's default, as in Minari.
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(minari_path))
    assert loc.search_roots() == [minari_path, r2_path, loc.REPO_DATASETS, installed]
    assert [x.name for x in loc.search_locations()] == [
        "$MINARI_DATASETS_PATH",
        "$R2WRAP_DATASETS_PATH",
        "source tree",
        "r2wrap-datasets",
        "~/.minari/datasets",
    ]


def test_each_place_wins_over_the_later_ones(
    clean_env: Path, installed: Path, outside_clone: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari_path, r2_path, home = tmp_path / "minari-path", tmp_path / "r2-path", clean_env / ".minari" / "datasets"
    for root in (minari_path, r2_path, installed, home):
        _stub_dataset(root)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(minari_path))
    monkeypatch.setenv("R2WRAP_DATASETS_PATH", str(r2_path))
    for root in (minari_path, r2_path):
        assert loc.dataset_dir(REACH) == root / REACH
        shutil.rmtree(root / "r2wrap")
    assert loc.dataset_dir(REACH) == installed / REACH
    monkeypatch.delenv("MINARI_DATASETS_PATH")  # ~/.minari/datasets is searched again, after the installed data
    assert loc.dataset_dir(REACH) == installed / REACH
    shutil.rmtree(installed / "r2wrap")
    assert loc.dataset_dir(REACH) == home / REACH
    assert loc.list_dataset_ids() == {REACH: home / REACH}


def test_a_clone_reads_its_source_tree_before_the_installed_copy(clean_env: Path, installed: Path) -> None:
    _stub_dataset(installed)
    assert loc.in_clone()
    assert loc.dataset_dir(REACH) == loc.REPO_DATASETS / REACH


def test_installed_data_loads_with_its_digest_checked(
    clean_env: Path, installed: Path, outside_clone: None, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("minari")
    shutil.copytree(loc.REPO_DATASETS / REACH, installed / REACH)
    shutil.copy(loc.REPO_DATASETS / "SHA256SUMS", installed / "SHA256SUMS")
    ds = load(REACH)
    assert ds.total_episodes == 100 and Path(ds.storage.data_path).is_relative_to(installed)

    assert main(["datasets", "list"]) == 0
    listed = capsys.readouterr().out
    assert f"{REACH}  {installed / REACH}" in listed and "source tree" not in listed
    assert f"r2wrap-datasets: {installed}" in listed

    _flip_observation_bytes(installed / REACH / "data" / "main_data.hdf5")  # the file still opens
    with pytest.raises(CorruptDatasetError, match=r"main_data.hdf5 differs from .*SHA256SUMS"):
        load(REACH)


def test_a_missing_shipped_dataset_names_every_place_and_how_to_get_it(
    clean_env: Path, outside_clone: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("R2WRAP_DATASETS_PATH", str(tmp_path / "nowhere"))
    with pytest.raises(InvalidParameterError) as info:
        load(REACH)
    msg = str(info.value)
    assert "unknown" not in msg and f"dataset {REACH!r} ships with r2wrap but is not installed" in msg
    for place in (
        "$MINARI_DATASETS_PATH (not set)",
        f"$R2WRAP_DATASETS_PATH: {tmp_path / 'nowhere'} (does not exist)",
        'r2wrap-datasets (not installed: pip install "r2wrap[datasets]")',
        f"~/.minari/datasets: {clean_env / '.minari' / 'datasets'} (does not exist)",
    ):
        assert place in msg
    assert 'pip install "r2wrap[datasets]"' in msg and "`r2wrap datasets build metaworld/reach-v3`" in msg
    assert "source tree" not in msg and "build_all.py" not in msg  # outside a clone there is none


def test_a_missing_shipped_dataset_in_a_clone_names_the_source_tree_and_the_build_script(
    clean_env: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    clone = tmp_path / "clone"
    (clone / "datasets" / "minari").mkdir(parents=True)
    (clone / "pyproject.toml").write_text("")
    (clone / "datasets" / "minari" / "SHA256SUMS").write_text("")
    monkeypatch.setattr(loc, "_CLONE", clone)
    monkeypatch.setattr(loc, "REPO_DATASETS", clone / "datasets" / "minari")
    with pytest.raises(InvalidParameterError) as info:
        load(REACH)
    msg = str(info.value)
    assert f"source tree: {clone / 'datasets' / 'minari'}; r2wrap-datasets (not installed" in msg
    assert "(in a clone: python datasets/build_all.py)" in msg


@pytest.mark.parametrize(
    ("ds_id", "says"),
    [
        (
            "r2wrap/metaworld-rech-v3/expert-v0",
            f"unknown dataset 'r2wrap/metaworld-rech-v3/expert-v0'; closest: {REACH}",
        ),
        ("r2wrap/metaworld-reach-v3/expert-v7", "closest: r2wrap/metaworld-reach-v3/expert-v"),  # no expert 7
        ("r2wrap/nope/expert-v0", "unknown dataset 'r2wrap/nope/expert-v0'; valid: "),  # nothing close
        (
            "r2wrap/metaworld-push-v3/expert-noise0p1-v0",
            "was not found (looked in: $MINARI_DATASETS_PATH (not set);",
        ),
    ],
)
def test_ids_found_nowhere(clean_env: Path, outside_clone: None, ds_id: str, says: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        load(ds_id)
    msg = str(info.value)
    assert says in msg and "\n" not in msg
    if "push-v3" in ds_id:  # an id an expert records: the build line, not "unknown"
        assert "unknown" not in msg and "`r2wrap datasets build metaworld/push-v3 --noise 0.1`" in msg


def test_list_without_any_data_says_how_to_get_it(
    clean_env: Path, outside_clone: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["datasets", "list"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("search order (the first that has an id wins):\n  1. $MINARI_DATASETS_PATH (not set)\n")
    for ds_id in SHIPPED:
        assert f"{ds_id}  (shipped, not found: `r2wrap datasets build " in out
    assert "r2wrap datasets build metaworld/reach-v3 --expert-version 1`" in out
    assert f'{len(SHIPPED)} shipped dataset(s) not found: pip install "r2wrap[datasets]"\n' in out
