"""Tools for testing R² semantics in your own project (also a pytest plugin, see ``plugin``).

- :func:`check_env`: is an env ready for R² (success signal, termination on success, time limits
  as truncations, spaces, seeding)? Returns a :class:`Report`.
- :class:`TaggedEnv` and :func:`make_tagged_vec_env`: test envs whose observations say which
  env, episode and step they are, with a scripted success step.
- :func:`assert_relabelled`: every stored transition's reward against the truth of its episode.
"""

from r2wrap.testing.checker import EnvCheckError, Issue, Report, check_env
from r2wrap.testing.envs import TaggedEnv, make_tagged_vec_env, tagged_envs
from r2wrap.testing.reference import (
    EpisodeTruth,
    episode_timeline,
    episode_truth,
    reference_bonuses,
    reference_rewards,
)
from r2wrap.testing.relabelled import Checked, RelabelAssertionError, assert_relabelled

__all__ = [
    "Checked",
    "EnvCheckError",
    "EpisodeTruth",
    "Issue",
    "RelabelAssertionError",
    "Report",
    "TaggedEnv",
    "assert_relabelled",
    "check_env",
    "episode_timeline",
    "episode_truth",
    "make_tagged_vec_env",
    "reference_bonuses",
    "reference_rewards",
    "tagged_envs",
]
