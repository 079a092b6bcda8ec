"""``r2wrap compare`` on a tiny budget: runs per method × seed, a table, a CSV and a plot."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from r2wrap.errors import InvalidParameterError


def _run(argv: list[str]) -> int:
    from r2wrap.cli import compare

    parser = argparse.ArgumentParser()
    compare.add_parser(parser.add_subparsers())
    args = parser.parse_args(["compare", *argv])
    return int(args.func(args))


TINY = [
    "--set",
    "learning_starts=20",
    "--set",
    "net_arch=[8]",
    "--set",
    "batch_size=8",
    "--set",
    "buffer_size=500",
    "--set",
    "checkpoint_every=0",
    "--no-progress",
]


def test_compare_writes_table_csv_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    argv = [
        "r2wrap.testing.envs:TaggedEnv",
        "--methods",
        "sac,r2",
        "--seeds",
        "0,1",
        "--steps",
        "40",
        "--eval-every",
        "20",
        "--eval-episodes",
        "2",
        "--out",
        str(out),
        *TINY,
    ]
    assert _run(argv) == 0
    text = capsys.readouterr().out
    assert "| sac | 2 |" in text and "| r2 | 2 |" in text
    with open(out / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["seed"]) for r in rows] == [("sac", "0"), ("sac", "1"), ("r2", "0"), ("r2", "1")]
    assert (out / "comparison.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "r2-seed1" / "curve.csv").is_file()
    # a second call keeps the finished runs
    assert _run(argv) == 0
    assert capsys.readouterr().out.count("(finished)") == 4


def test_compare_refuses_bad_lists(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="`--seeds` should be a comma-separated list"):
        _run(["x:Y", "--seeds", "0,a", "--out", str(tmp_path)])
    with pytest.raises(InvalidParameterError, match="unknown method"):
        _run(["r2wrap.testing.envs:TaggedEnv", "--methods", "sac,ddpg", "--out", str(tmp_path)])
