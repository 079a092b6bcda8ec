"""SAC-R² with the shipped demos learns pybullet/reach-target-v0 where SAC without demos does not (slow).

The runs are the Table 1 grid's first 10k steps (``python benchmarks/table1.py --tasks
pybullet-reach-target-v0 --methods sac,r2 --seeds 0``: the same ``r2wrap train`` options, seed 0,
50 evaluation episodes every 2500 steps), so on this CPU build they give the grid's curve. Measured
there (benchmarks/results/table1/pybullet-reach-target-v0/{sac,r2}-seed0/curve.csv): at 10k steps
SAC 0.00, SAC-R² (R² + the 50/50 demo mix) 0.52; about 4 minutes for the pair on one core.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

pytest.importorskip("pybullet")

from r2wrap.training import TrainConfig, train

TASK = "pybullet/reach-target-v0"
STEPS = 10_000


def _final_success(method: str, run_dir: Path) -> float:
    cfg = TrainConfig(
        task=TASK,
        method=method,
        demos=None if method == "sac" else "r2wrap/pybullet-reach-target-v0/expert-v0",
        steps=STEPS,
        seed=0,
        eval_every=2500,
        eval_episodes=50,
        checkpoint_every=STEPS,
        run_dir=str(run_dir),
        progress=False,
        threads=1,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return train(cfg).final_success_rate


@pytest.mark.slow
def test_sac_r2_with_demos_beats_sac_without_on_pybullet_reach(tmp_path: Path) -> None:
    sac = _final_success("sac", tmp_path / "sac")
    r2 = _final_success("r2", tmp_path / "r2")
    assert sac <= 0.10, sac
    assert r2 >= sac + 0.30, (r2, sac)
