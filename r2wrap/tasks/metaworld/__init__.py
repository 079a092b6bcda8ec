"""Meta-World v3's 50 tasks (``metaworld/<task>``; the bare Meta-World name works too): the suite's entry.

Importing this package does not import Meta-World; building a task needs ``pip install "r2wrap[metaworld]"``.
The env is :class:`r2wrap.tasks.metaworld.env.MetaWorldTask`, the expert
:class:`r2wrap.tasks.metaworld.experts.Expert`.
"""

from __future__ import annotations

from r2wrap.tasks._suite import Suite
from r2wrap.tasks.metaworld.experts import POLICY_VERSIONS, Expert
from r2wrap.tasks.metaworld.names import EPISODE_LIMITS, METAWORLD_V3, metaworld_name

__all__ = ["EPISODE_LIMITS", "METAWORLD", "METAWORLD_V3", "metaworld_name"]

#: The Meta-World v3 suite: ``metaworld/<task>`` (the bare Meta-World name works too).
METAWORLD = Suite(
    prefix="metaworld",
    limits=EPISODE_LIMITS,
    gym_prefix="r2wrap/MetaWorld-",
    # The shipped datasets record this entry point in their env spec (r2wrap.tasks.metaworld_env
    # hands the class on): another string would change their metadata.
    entry_point="r2wrap.tasks.metaworld_env:MetaWorldTask",
    env_options=(
        "num_goals",
        "goal_seed",
        "relative_features",
        "render_mode",
        "camera_name",
        "camera_id",
        "width",
        "height",
    ),
    bare_names=True,
    requirement="metaworld",
    expert=Expert,
    expert_versions=POLICY_VERSIONS,
    simulator="metaworld",
)
