"""Checkpoint folders: atomic replacement, recovery after a kill at any point, write failures."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from r2wrap.errors import R2Error
from r2wrap.training.checkpoint import CheckpointWriteError, latest_checkpoint, read_meta, write_checkpoint


def _writer(text: str) -> Callable[[Path], object]:
    return lambda folder: (folder / "data.txt").write_text(text)


def test_latest_and_prune(tmp_path: Path) -> None:
    assert latest_checkpoint(tmp_path / "none") is None
    write_checkpoint(tmp_path, 10, _writer("a"))
    p = write_checkpoint(tmp_path, 20, _writer("b"), {"note": 1})
    assert latest_checkpoint(tmp_path) == p and (p / "data.txt").read_text() == "b"
    meta = read_meta(p)
    assert meta["step"] == 20 and meta["note"] == 1 and meta["files"] == {"data.txt": 1}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["LATEST", "step-000000020"]
    write_checkpoint(tmp_path, 30, _writer("c"), keep=2)
    write_checkpoint(tmp_path, 40, _writer("d"), keep=2)
    assert sorted(x.name for x in tmp_path.glob("step-*")) == ["step-000000030", "step-000000040"]


def test_the_same_step_again_gets_a_new_folder(tmp_path: Path) -> None:
    write_checkpoint(tmp_path, 10, _writer("a"))
    p = write_checkpoint(tmp_path, 10, _writer("b"))
    assert p.name == "step-000000010-1" and latest_checkpoint(tmp_path) == p
    assert [x.name for x in tmp_path.glob("step-*")] == ["step-000000010-1"]


def test_a_failing_writer_keeps_the_previous_checkpoint(tmp_path: Path) -> None:
    good = write_checkpoint(tmp_path, 10, _writer("good"))

    def full_disk(folder: Path) -> None:
        (folder / "half.bin").write_bytes(b"x" * 10)
        raise OSError(28, "No space left on device")

    with pytest.raises(CheckpointWriteError, match="No space left on device.*previous checkpoint is intact"):
        write_checkpoint(tmp_path, 20, full_disk)
    assert issubclass(CheckpointWriteError, R2Error)
    assert latest_checkpoint(tmp_path) == good and (good / "data.txt").read_text() == "good"
    assert not list(tmp_path.glob(".tmp-*"))


@pytest.mark.parametrize("stage", ["tmp-written", "renamed-not-pointed", "pointer-garbage"])
def test_a_kill_at_any_stage_leaves_a_complete_latest(tmp_path: Path, stage: str) -> None:
    good = write_checkpoint(tmp_path, 10, _writer("good"))
    if stage == "tmp-written":  # killed while writing: a temporary folder without meta.json
        (tmp_path / ".tmp-step-000000020-999").mkdir()
        (tmp_path / ".tmp-step-000000020-999" / "data.txt").write_text("half")
        assert latest_checkpoint(tmp_path) == good
        assert not list(tmp_path.glob(".tmp-*"))  # cleaned up
    elif stage == "renamed-not-pointed":  # killed between the rename and the LATEST update
        new = tmp_path / "step-000000020"
        new.mkdir()
        (new / "meta.json").write_text('{"step": 20}')
        assert latest_checkpoint(tmp_path) == good  # LATEST still names a complete one
        (tmp_path / "LATEST").unlink()
        assert latest_checkpoint(tmp_path) == new  # without a pointer: the newest complete folder
    else:
        (tmp_path / "LATEST").write_text("../../etc\n")
        assert latest_checkpoint(tmp_path) == good


def test_unreadable_meta(tmp_path: Path) -> None:
    (tmp_path / "step-000000001").mkdir()
    (tmp_path / "step-000000001" / "meta.json").write_text("{")
    with pytest.raises(R2Error, match="is unreadable"):
        read_meta(tmp_path / "step-000000001")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_root(tmp_path: Path) -> None:
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(CheckpointWriteError):
            write_checkpoint(tmp_path / "checkpoints", 1, _writer("x"))
    finally:
        tmp_path.chmod(0o700)
