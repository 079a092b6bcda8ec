# The README's "Test your own env" example, verbatim up to the marker, so it is proven to pass.
from stable_baselines3 import SAC

from r2wrap import RewardRelabelWrapper
from r2wrap.sb3 import R2Callback
from r2wrap.testing import assert_relabelled, check_env


def test_my_env_and_relabelling(r2_tagged_vec_env):
    check_env(RewardRelabelWrapper(MyEnv(), gamma=0.99)).raise_if_failed()
    venv = r2_tagged_vec_env(n_envs=2, success_at=[4, None], max_episode_steps=6, gamma=0.99)
    model = SAC("MlpPolicy", venv, learning_starts=1_000, buffer_size=50)  # the buffer wraps
    model.learn(60, callback=R2Callback(horizon=2, bonus=10.0, adaptive=False, decay=False))
    assert assert_relabelled(model.replay_buffer, env=venv, horizon=2, bonus=10.0).successful > 0


# --- end of the README example. `MyEnv` stands for the reader's own env: ---
from functools import partial  # noqa: E402

from r2wrap.testing import TaggedEnv  # noqa: E402

MyEnv = partial(TaggedEnv, success_at=3)
