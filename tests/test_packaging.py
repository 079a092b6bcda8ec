"""One version everywhere, and what a release carries: LICENSE, CHANGELOG.md, CITATION.cff, the datasets' package."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import r2wrap
from r2wrap._version import __version__
from r2wrap.cli.main import main
from r2wrap.datasets import SHIPPED
from r2wrap.datasets.digest import read_checksums
from r2wrap.datasets.location import DATA_DISTRIBUTION, DATA_FOLDER, DATA_PACKAGE

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
DATA_PYPROJECT = tomllib.loads((ROOT / "datasets" / "pyproject.toml").read_text())


def test_the_version_is_written_once_and_read_by_the_build_and_the_package() -> None:
    assert r2wrap.__version__ == __version__
    assert "version" not in PYPROJECT["project"] and "version" in PYPROJECT["project"]["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "r2wrap._version.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", __version__)
    written = [p for p in ROOT.glob("r2wrap/**/*.py") if re.search(r"^__version__ = ", p.read_text(), re.M)]
    assert written == [ROOT / "r2wrap" / "_version.py"]


def test_version_flag(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out == f"r2wrap {__version__}\n"


def test_changelog_has_unreleased_and_this_version() -> None:
    text = (ROOT / "CHANGELOG.md").read_text()
    heads = re.findall(r"^## \[(.+?)\]", text, re.M)
    assert heads[0] == "Unreleased" and __version__ in heads
    assert "Keep a Changelog" in text


def test_citation_names_this_version_and_the_paper() -> None:
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and cff["license"] == "MIT"
    assert str(cff["version"]) == __version__
    paper = cff["preferred-citation"]
    assert (
        paper["title"] == "Reward Relabelling for combined Reinforcement and Imitation Learning on sparse-reward tasks"
    )
    assert [a["family-names"] for a in paper["authors"]] == ["Bujalance", "Moutarde"] and paper["year"] == 2023
    assert "AAMAS 2023" in paper["collection-title"]


def test_licence_is_mit_and_the_datasets_carry_the_same() -> None:
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the r2wrap authors" in text
    assert (ROOT / "datasets" / "LICENSE").read_text() == text
    assert PYPROJECT["project"]["license"] == DATA_PYPROJECT["project"]["license"] == "MIT"


def test_the_datasets_extra_pulls_the_datasets_distribution_at_its_version() -> None:
    packaging = pytest.importorskip("packaging.requirements")
    extra = PYPROJECT["project"]["optional-dependencies"]["datasets"]
    (req,) = [packaging.Requirement(r) for r in extra if r.startswith(DATA_DISTRIBUTION)]
    assert DATA_PYPROJECT["project"]["name"] == DATA_DISTRIBUTION
    assert req.specifier.contains(DATA_PYPROJECT["project"]["version"])
    assert "r2wrap[minari]" in extra  # load needs minari and h5py


def test_the_datasets_distribution_packs_every_shipped_dataset_and_its_checksums() -> None:
    config = DATA_PYPROJECT["tool"]["setuptools"]
    assert config["package-dir"] == {f"{DATA_PACKAGE}.{DATA_FOLDER}": DATA_FOLDER}
    patterns = config["package-data"][f"{DATA_PACKAGE}.{DATA_FOLDER}.r2wrap"]
    minari = ROOT / "datasets" / DATA_FOLDER
    packed = {p for pattern in patterns for p in (minari / "r2wrap").glob(pattern) if p.is_file()}
    assert packed == {p for p in (minari / "r2wrap").rglob("*") if p.is_file()}  # nothing left behind
    sums = read_checksums(minari)
    for ds_id in SHIPPED:
        assert {f"{ds_id}/data/main_data.hdf5", f"{ds_id}/data/metadata.json"} <= set(sums)
    assert config["package-data"][f"{DATA_PACKAGE}.{DATA_FOLDER}"] == ["SHA256SUMS"]


def test_extras_for_the_demo_and_for_development() -> None:
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert [re.split("[=<>]", r)[0] for r in extras["docs"]] == ["sphinx", "furo", "myst-parser", "sphinx-copybutton"]
    assert "r2wrap[all,ray,docs,rl-zoo3]" in extras["dev"] and {"build", "twine"} <= set(extras["dev"])
    makefile = (ROOT / "Makefile").read_text()
    assert '-e ".[sb3,metaworld,minari]"' in makefile and '-e ".[dev]"' in makefile
    # Every set-up path installs the CPU build of torch before anything that could pull a CUDA one.
    setups = re.findall(r"^\$\((?:DEMO_)?STAMP\): .*\n((?:\t.*\n)+)", makefile, re.M)
    assert len(setups) == 2 and all(s.index("$(venv_with_torch)") < s.index("$(PIP) -e") for s in setups)
    assert "\t$(PIP) torch==2.13.0\n" in makefile
