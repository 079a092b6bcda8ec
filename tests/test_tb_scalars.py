"""studies/ibrl-choices/tb_scalars.py: TensorBoard scalars of a run folder, averaged per window of steps."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

from tests._scripts import load_script


def test_doctests() -> None:
    result = doctest.testmod(load_script("studies/ibrl-choices/tb_scalars.py"))
    assert result.attempted > 0 and result.failed == 0


def test_reads_a_run_folders_log_and_writes_the_table(tmp_path: Path) -> None:
    from torch.utils.tensorboard import SummaryWriter

    tb = load_script("studies/ibrl-choices/tb_scalars.py")
    run = tmp_path / "coffee-push-v3" / "ibrl-seed0"
    writer = SummaryWriter(str(run / "tensorboard" / "sb3_1"))
    for step, value in ((100, 0.2), (900, 0.4), (1500, 1.0)):
        writer.add_scalar("train/bc_chosen", value, step)
    writer.close()
    out = tmp_path / "out.md"
    assert tb.main([str(run), "--tags", "train/bc_chosen,train/none", "--every", "1000", "--out", str(out)]) == 0
    text = out.read_text()
    assert "## coffee-push-v3/ibrl-seed0" in text
    assert "| 0–1000 | 0.30 | – |" in text and "| 1000–2000 | 1.00 | – |" in text and "2000–" not in text


def test_a_folder_without_a_log_says_so(tmp_path: Path) -> None:
    tb = load_script("studies/ibrl-choices/tb_scalars.py")
    with pytest.raises(SystemExit, match="no TensorBoard event file"):
        tb.main([str(tmp_path), "--tags", "train/ent_coef"])


def test_window_means_match_a_loop_over_the_points() -> None:
    import numpy as np

    from r2wrap.bench.tensorboard import window_means

    rng = np.random.default_rng(0)
    points = sorted((int(s), float(v)) for s, v in zip(rng.integers(0, 1000, 200), rng.random(200), strict=True))
    ends, width = [0, 100, 250, 600, 999, 2000], 130
    expected = []
    for end in ends:
        inside = [v for s, v in points if end - width < s <= end]
        expected.append(sum(inside) / len(inside) if inside else np.nan)
    np.testing.assert_allclose(window_means(points, ends, width), expected)
