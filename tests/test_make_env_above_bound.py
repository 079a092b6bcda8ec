"""``make_env(..., allow_above_bound=True)`` reaches ``RewardRelabelWrapper``: a bonus above eq. (1) on purpose."""

from __future__ import annotations

import gymnasium as gym
import pytest

from r2wrap import RewardRelabelWrapper
from r2wrap.bound import max_bonus
from r2wrap.errors import BonusAboveBoundError
from r2wrap.tasks import make_env
from r2wrap.tasks.registry import WRAPPER_OPTIONS

pytest.importorskip("pybullet")

TASK = "pybullet/reach-target-v0"


def test_make_env_passes_allow_above_bound_to_the_wrapper() -> None:
    assert "allow_above_bound" in WRAPPER_OPTIONS
    above = 1.5 * max_bonus(100.0, 5, 0.99)
    with pytest.raises(BonusAboveBoundError, match="allow_above_bound=True"):
        make_env(TASK, gamma=0.99, bonus=above)
    with pytest.warns(UserWarning, match="above the bound"):
        env = make_env(TASK, gamma=0.99, bonus=above, allow_above_bound=True)
    assert isinstance(env, RewardRelabelWrapper) and env.schedule.value == pytest.approx(above)
    # env.spec records the option, so the env rebuilds from it (as a Minari dataset's env does)
    with pytest.warns(UserWarning, match="above the bound"):
        again = gym.make(env.spec)
    assert again.get_wrapper_attr("schedule").value == pytest.approx(above)
