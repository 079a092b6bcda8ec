"""The SB3 (and torch) code that r2wrap restates is still the code it was restated from (SB3 2.9.2).

``r2wrap.baselines._sac.HookedSAC.train`` restates ``SAC.train`` (same order of operations, with
hooks); its fast paths restate SB3's critic and actor forward passes, its squashed-Gaussian
sampling (with torch's ``Normal``) and ``polyak_update``; ``r2wrap.baselines.rlpd`` restates
``ContinuousCritic``'s ``forward`` and ``q1_forward``. When a release changes any of them these
hashes fail: read the new source against the restatement, carry the change over, then record the
new hash. SAC.train is the same in SB3 2.7.0 and 2.8.0; 2.7.0's distributions and
``polyak_update`` differ from 2.9.2's in type hints and ``zip_strict`` only, and fail here.
"""

from __future__ import annotations

import hashlib
import inspect
from typing import Any

import pytest
import stable_baselines3
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    SquashedDiagGaussianDistribution,
    sum_independent_dims,
)
from stable_baselines3.common.policies import BaseModel, BasePolicy, ContinuousCritic
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch.distributions import Normal
from torch.distributions.utils import _standard_normal

RESTATED_FROM = "2.9.2"
_HOOKED = "r2wrap.baselines._sac"
_FAST = "r2wrap.baselines._fast"
#: What r2wrap restates -> (the function, sha256 of its ``inspect.getsource`` in SB3 2.9.2 / torch, where).
RESTATED: dict[str, tuple[Any, str, str]] = {
    "SAC.train": (
        SAC.train,
        "0ac7abe1c18ba7fe1b8a5bbf2b301b6fff4f4573aa02c4342187a953600ce50c",
        f"{_HOOKED}.HookedSAC.train",
    ),
    "ContinuousCritic.forward": (
        ContinuousCritic.forward,
        "4ca87cecd2b49c96f297df5e3b7ef1688c33980a53d8b90dfa47455deee95055",
        f"{_FAST}.critic_values and r2wrap.baselines.rlpd.LayerNormContinuousCritic.forward",
    ),
    "ContinuousCritic.q1_forward": (
        ContinuousCritic.q1_forward,
        "9aed4217ecb702a42d2a101d98ddb2ecf19987eff22ec11ee4fb2f567aa980c8",
        "r2wrap.baselines.rlpd.LayerNormContinuousCritic.q1_forward",
    ),
    "polyak_update": (
        polyak_update,
        "5afd82af83e95f94e2d4e8e7100ebc0f9c085b350f389f3f33ffebec60c5404b",
        f"{_HOOKED}.HookedSAC._target_update",
    ),
    "SACPolicy.set_training_mode": (
        SACPolicy.set_training_mode,
        "ba62c3a3e4cb08bc2aafcf867520eb9a222df9fdc405a0d0dcf2ef5219b4b596",
        f"{_FAST}.sac_training_mode",
    ),
    "BaseModel.set_training_mode": (
        BaseModel.set_training_mode,
        "d4943605bd6a6f4502d49c49eaa849a910d5c1dbdf282dc8c33619412ce4f1a8",
        f"{_FAST}.flat_training_mode (via sac_training_mode)",
    ),
    "BasePolicy.predict": (
        BasePolicy.predict,
        "47903eef7db6a63f80543db7f2e54891707da2aa103e6602358481a3974ed873",
        f"{_FAST}.predict",
    ),
    "SACPolicy._predict": (
        SACPolicy._predict,
        "0b3b15624f095c915082e9e8014c24d248ab72d3a38f972e4de46c78bdabbfa0",
        f"{_FAST}.sac_predict",
    ),
    "Actor.get_action_dist_params": (
        Actor.get_action_dist_params,
        "63d37856ae4b06fdb910b739b02d523ad9ad27a5980a2b55ba4893141964b354",
        f"{_FAST}.dist_params",
    ),
    "Actor.action_log_prob": (
        Actor.action_log_prob,
        "302263a5b73bcb41ddd41b61a6c49b609067cf7adf2431fdc8aaa2ee0e124465",
        f"{_FAST}.sample_actions",
    ),
    "Actor.forward": (
        Actor.forward,
        "c5cee127260964355660618b70434b0472e987ce6fd1af4b1969543863be7f9b",
        f"{_FAST}.policy_actions and {_HOOKED}.HookedSAC._mean_action (tanh of the mean)",
    ),
    "SquashedDiagGaussianDistribution.log_prob_from_params": (
        SquashedDiagGaussianDistribution.log_prob_from_params,
        "76c43ef938ddacb6ba90bf29f780f35ed196b24a852be577c5c074aca6c57abb",
        f"{_FAST}.squashed_samples",
    ),
    "SquashedDiagGaussianDistribution.sample": (
        SquashedDiagGaussianDistribution.sample,
        "be8a3ac269d12faa1d6a22ea9115f2c0cad5656f0aeb4da609db340471675452",
        f"{_FAST}.squashed_samples",
    ),
    "SquashedDiagGaussianDistribution.log_prob": (
        SquashedDiagGaussianDistribution.log_prob,
        "6b3d300d961d4cc6bca080fd7a4132e044fcf099b8fb165bb84d5639ae4e571f",
        f"{_FAST}.squashed_samples",
    ),
    "SquashedDiagGaussianDistribution.mode": (
        SquashedDiagGaussianDistribution.mode,
        "dae4b963c021135863028a016b539c799417bceaa2cbb5028e2a1e69faaab564",
        f"{_HOOKED}.HookedSAC._mean_action",
    ),
    "DiagGaussianDistribution.proba_distribution": (
        DiagGaussianDistribution.proba_distribution,
        "ae7e9a25bc2f65d7d214b222f424ccf1833925da26292c986d04288d5c9b82d3",
        f"{_FAST}.squashed_samples",
    ),
    "DiagGaussianDistribution.actions_from_params": (
        DiagGaussianDistribution.actions_from_params,
        "1cb277bb2cf89dcf5cb6e184c399db67ef8ff44d06d31688b6d307e911bd3fb4",
        f"{_FAST}.squashed_samples",
    ),
    "DiagGaussianDistribution.log_prob": (
        DiagGaussianDistribution.log_prob,
        "b9fff6ca39b95bc9803bafecff85fbe9e4f18a3f4ad8cbd6f66db98d68569dea",
        f"{_FAST}.squashed_samples",
    ),
    "DiagGaussianDistribution.sample": (
        DiagGaussianDistribution.sample,
        "0d473817b136a0b706a513b4b4dcbe52d5f61cf231ea810d7d53995f8e0cfd9e",
        f"{_FAST}.squashed_samples",
    ),
    "DiagGaussianDistribution.mode": (
        DiagGaussianDistribution.mode,
        "adbe6d88ca17f78ecc81541dac37b527e3886fc36e3fcdac3500ac6270b8b5e7",
        f"{_HOOKED}.HookedSAC._mean_action",
    ),
    "sum_independent_dims": (
        sum_independent_dims,
        "776b3f88ba1623ffa15162021c02a2b6284483f32af21c081d4f77f426d74f54",
        f"{_FAST}.squashed_samples",
    ),
    # torch's Normal, which SB3's distribution builds (torch 2.13)
    "torch Normal.rsample": (
        Normal.rsample,
        "3917a2049f93a178daea5c16d3fe6da419e139d0ae48e92be8abfd26ba1bc94b",
        f"{_FAST}.squashed_samples",
    ),
    "torch Normal.log_prob": (
        Normal.log_prob,
        "5926b48dceb852134bbf9eb11a5049f91598fb240b129bf8a108e7050a4867b3",
        f"{_FAST}.squashed_samples",
    ),
    "torch Normal.mean": (
        Normal.mean.fget,
        "7826338a3b3e8456bb27d87c06d3cb39a2cae36dae03bc6fa4c6d0b3ae51fb87",
        f"{_HOOKED}.HookedSAC._mean_action",
    ),
    "torch _standard_normal": (
        _standard_normal,
        "420c2c4ce5973cfbf406910d229e52f3070fffd4e556c160c31c1ec8bbb90db1",
        f"{_FAST}.squashed_samples",
    ),
}


@pytest.mark.parametrize("name", sorted(RESTATED))
def test_restated_source_is_unchanged(name: str) -> None:
    function, sha256, restated_by = RESTATED[name]
    digest = hashlib.sha256(inspect.getsource(function).encode()).hexdigest()
    assert digest == sha256, (
        f"{name} of stable-baselines3 {stable_baselines3.__version__} / torch {torch.__version__} is not the "
        f"one {restated_by} restates (SB3 {RESTATED_FROM}). Compare the two, carry any change in the order of "
        "operations, detaching, random draws, target update or logged keys over to the restatement "
        "(tests/test_baselines_core.py and tests/test_baselines_fast_paths.py check it against SB3 bit for "
        f"bit), then record sha256 {digest} here."
    )
