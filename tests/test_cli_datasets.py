"""``r2wrap datasets build|list|show|verify`` end to end on a tiny dataset."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from r2wrap.cli.main import main
from r2wrap.datasets.location import REPO_DATASETS

pytest.importorskip("minari")
pytest.importorskip("metaworld")
pytestmark = pytest.mark.filterwarnings("ignore:Constant")

TINY = "r2wrap/metaworld-reach-v3/expert-noise0p05-v0"


def test_build_list_show_verify(r2_minari_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["datasets", "build", "metaworld/reach-v3", "--episodes", "2", "--seed", "1", "--noise", "0.05"]
    assert main(args) == 0
    out = capsys.readouterr()
    assert f"wrote {TINY}" in out.out and "2 episodes" in out.out and "expert success rate 1.000" in out.out
    assert "100%" in out.err  # the progress bar

    assert main(["datasets", "list"]) == 0
    listed = capsys.readouterr().out
    assert TINY in listed and "r2wrap/metaworld-sweep-into-v3/expert-v0" in listed

    assert main(["datasets", "show", TINY]) == 0
    shown = capsys.readouterr().out
    for needle in ("episodes:            2", "expert success rate: 1.0", "mean length:", "noise:               0.05"):
        assert needle in shown

    assert main(["datasets", "verify", TINY]) == 0
    verified = capsys.readouterr().out
    assert "skip  sha256 main_data.hdf5" in verified and "ok    spaces" in verified and f"{TINY}: verified" in verified

    assert main(["datasets", "build", "metaworld/reach-v3", "--episodes", "2", "--seed", "1", "--noise", "0.05"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_verify_shipped_and_tampered(r2_minari_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["datasets", "verify", "r2wrap/metaworld-drawer-close-v3/expert-v0"]) == 0
    assert "ok    sha256 main_data.hdf5: matches SHA256SUMS" in capsys.readouterr().out
    ds = "r2wrap/metaworld-reach-v3/expert-v0"
    shutil.copytree(REPO_DATASETS / ds, r2_minari_path / ds)
    shutil.copy(REPO_DATASETS / "SHA256SUMS", r2_minari_path / "SHA256SUMS")
    meta = r2_minari_path / ds / "data" / "metadata.json"
    meta.write_text(meta.read_text().replace('"total_steps": 4960', '"total_steps": 4961'))
    assert main(["datasets", "verify", ds]) == 1
    out = capsys.readouterr().out
    assert "FAIL  sha256 metadata.json" in out and "FAIL  total steps" in out and "FAILED" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["datasets", "show", "r2wrap/metaworld-reach-v3/expert-v7"], "valid: "),
        (["datasets", "verify", "nope"], "unknown dataset 'nope'"),
        (["datasets", "build", "metaworld/rech-v3", "--episodes", "1"], "closest: metaworld/reach-v3"),
        (["datasets", "build", "metaworld/reach-v3", "--episodes", "0"], "`episodes` should be"),
    ],
)
def test_errors_are_one_line(r2_minari_path: Path, capsys: pytest.CaptureFixture[str], argv: list, needle: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_corrupt_file_is_one_line(r2_minari_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ds = "r2wrap/metaworld-reach-v3/expert-v0"
    shutil.copytree(REPO_DATASETS / ds, r2_minari_path / ds)
    h5 = r2_minari_path / ds / "data" / "main_data.hdf5"
    h5.write_bytes(h5.read_bytes()[:1000])
    assert main(["datasets", "show", ds]) == 2
    err = capsys.readouterr().err
    assert str(h5) in err and len(err.strip().splitlines()) == 1
