"""The SB3 code that r2wrap restates is still the code it was restated from (SB3 2.9.2).

``r2wrap.baselines._sac.HookedSAC.train`` restates ``SAC.train`` (same order of operations, with
hooks), and ``r2wrap.baselines.rlpd.LayerNormContinuousCritic`` restates ``ContinuousCritic``'s
``forward`` and ``q1_forward``. When an SB3 release changes any of them these hashes fail: read
the new source against the restatement (the order of the entropy, critic and actor steps, what is
detached, the Polyak update, the logged keys), carry the change over, then record the new hash.
"""

from __future__ import annotations

import hashlib
import inspect

import pytest
import stable_baselines3
from stable_baselines3 import SAC
from stable_baselines3.common.policies import ContinuousCritic

RESTATED_FROM = "2.9.2"
#: sha256 of ``inspect.getsource`` of each restated SB3 function, as SB3 2.9.2 ships it (2.7.0 and 2.8.0 alike).
SOURCE_SHA256 = {
    "SAC.train": "0ac7abe1c18ba7fe1b8a5bbf2b301b6fff4f4573aa02c4342187a953600ce50c",
    "ContinuousCritic.forward": "4ca87cecd2b49c96f297df5e3b7ef1688c33980a53d8b90dfa47455deee95055",
    "ContinuousCritic.q1_forward": "9aed4217ecb702a42d2a101d98ddb2ecf19987eff22ec11ee4fb2f567aa980c8",
}
RESTATED_BY = {
    "SAC.train": "r2wrap.baselines._sac.HookedSAC.train",
    "ContinuousCritic.forward": "r2wrap.baselines.rlpd.LayerNormContinuousCritic.forward",
    "ContinuousCritic.q1_forward": "r2wrap.baselines.rlpd.LayerNormContinuousCritic.q1_forward",
}
FUNCTIONS = {
    "SAC.train": SAC.train,
    "ContinuousCritic.forward": ContinuousCritic.forward,
    "ContinuousCritic.q1_forward": ContinuousCritic.q1_forward,
}


@pytest.mark.parametrize("name", sorted(SOURCE_SHA256))
def test_restated_sb3_source_is_unchanged(name: str) -> None:
    source = inspect.getsource(FUNCTIONS[name])
    digest = hashlib.sha256(source.encode()).hexdigest()
    assert digest == SOURCE_SHA256[name], (
        f"stable-baselines3 {stable_baselines3.__version__}'s {name} is not the one {RESTATED_BY[name]} "
        f"restates (SB3 {RESTATED_FROM}; 2.7.0 and 2.8.0 ship the same source). Compare the two, carry "
        "any change in the order of operations, detaching, target update or logged keys over to the "
        "restatement (tests/test_baselines_core.py checks it step by step against SB3), then record "
        f"sha256 {digest} here."
    )
