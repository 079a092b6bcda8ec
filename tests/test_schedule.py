"""BonusSchedule: b·(1−ζ), the decay after a plateau, save/restore."""

from __future__ import annotations

import json

import pytest

from r2wrap import BonusAboveBoundError, BonusSchedule, InvalidParameterError


def test_adaptive_value_is_b_times_one_minus_zeta() -> None:
    s = BonusSchedule(17.1, decay=False)
    s.record_many([True] * 30 + [False] * 70)
    assert s.success_rate == pytest.approx(0.3)
    assert s.value == pytest.approx(17.1 * 0.7)


def test_window_keeps_only_last_episodes() -> None:
    s = BonusSchedule(10.0, window=3, decay=False)
    s.record_many([True, True, True, False, False])
    assert s.success_rate == pytest.approx(1 / 3)


def test_not_adaptive() -> None:
    s = BonusSchedule(10.0, adaptive=False, decay=False)
    s.record_many([True] * 50)
    assert s.value == 10.0


def test_decay_starts_after_patience_and_falls_linearly_to_zero() -> None:
    s = BonusSchedule(10.0, window=10, patience=5, decay_episodes=4, adaptive=False)
    s.record_many([True] * 10)  # zeta = 1 on a full window: best
    assert s.decay_factor == 1.0
    s.record_many([True] * 4)  # 4 episodes without improvement
    assert s.decay_start is None
    s.record(True)  # the 5th: decay starts now
    assert s.decay_start == 15
    factors = []
    for _ in range(5):
        s.record(True)
        factors.append(s.decay_factor)
    assert factors == pytest.approx([0.75, 0.5, 0.25, 0.0, 0.0])
    assert s.value == 0.0


def test_improvement_resets_patience() -> None:
    s = BonusSchedule(10.0, window=4, patience=3, decay_episodes=10)
    s.record_many([False, False, False, True])  # zeta .25, best
    s.record_many([False, False])  # .25, .25 (window F F T F? ) no improvement twice
    s.record(True)  # window [T, F, F, T]: .5 > .25 -> improvement
    assert s.since_improvement == 0 and s.decay_start is None


def test_never_succeeding_agent_keeps_its_bonus() -> None:
    s = BonusSchedule(10.0, window=5, patience=2, decay_episodes=2)
    s.record_many([False] * 100)
    assert s.decay_start is None and s.value == 10.0


def test_decay_off() -> None:
    s = BonusSchedule(10.0, window=2, patience=1, decay_episodes=1, decay=False, adaptive=False)
    s.record_many([True] * 20)
    assert s.value == 10.0


def test_state_roundtrip_continues_identically() -> None:
    a = BonusSchedule(10.0, window=6, patience=3, decay_episodes=5)
    outcomes = [True, False, True, True, False, True, True, True, False, True, True, True, True]
    a.record_many(outcomes[:7])
    state = json.loads(json.dumps(a.state_dict()))  # plain, JSON-serializable
    b = BonusSchedule.from_state_dict(state)
    for o in outcomes[7:]:
        a.record(o)
        b.record(o)
        assert (a.value, a.success_rate, a.decay_factor) == (b.value, b.success_rate, b.decay_factor)


def test_bound_checked_when_r_and_l_given() -> None:
    with pytest.raises(BonusAboveBoundError, match="17.1025"):
        BonusSchedule(20.0, success_reward=100.0, horizon=5, gamma=0.95)
    with pytest.warns(UserWarning):
        BonusSchedule(20.0, success_reward=100.0, horizon=5, gamma=0.95, allow_above_bound=True)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bonus": -1.0}, r"`bonus` \(b\) should be a finite number >= 0. Received -1.0"),
        ({"window": 0}, r"`window` should be an integer >= 1. Received 0"),
        ({"patience": 0}, r"`patience` should be an integer >= 1. Received 0"),
        ({"decay_episodes": -3}, r"`decay_episodes` should be an integer >= 1. Received -3"),
        ({"min_improvement": 1.5}, r"`min_improvement` should be a number in \[0, 1\). Received 1.5"),
    ],
)
def test_bad_inputs(kwargs: dict, match: str) -> None:
    args = {"bonus": 1.0, **kwargs}
    with pytest.raises(InvalidParameterError, match=match):
        BonusSchedule(args.pop("bonus"), **args)


def test_bad_state_names_missing_key() -> None:
    with pytest.raises(InvalidParameterError, match="'recent'"):
        BonusSchedule(1.0).load_state_dict({k: v for k, v in BonusSchedule(1.0).state_dict().items() if k != "recent"})


def test_zeta_counts_unplayed_episodes_as_failures() -> None:
    # one early success over a 100-episode window is zeta = 1/100, not 1 (which would wipe the bonus)
    s = BonusSchedule(10.0, window=100, decay=False)
    s.record(True)
    assert s.success_rate == pytest.approx(0.01)
    assert s.value == pytest.approx(9.9)
    s.record_many([False, True])
    assert s.success_rate == pytest.approx(0.02) and s.value == pytest.approx(9.8)


def test_zeta_reference_loop_over_a_partly_filled_window() -> None:
    outcomes = [True, False, False, True, True, False, True, True, True, True, False, True]
    s = BonusSchedule(10.0, window=5, decay=False)
    for k, outcome in enumerate(outcomes):
        s.record(outcome)
        last = outcomes[max(0, k + 1 - 5) : k + 1]
        assert s.success_rate == pytest.approx(sum(last) / 5)
        assert s.value == pytest.approx(10.0 * (1 - sum(last) / 5))


def test_a_gamma_above_one_is_refused_with_the_value_received() -> None:
    with pytest.raises(InvalidParameterError, match="Received 1.5"):
        BonusSchedule(5.0, gamma=1.5)


def test_make_schedule_lives_in_schedule_and_its_old_path_warns() -> None:
    from r2wrap.schedule import make_schedule

    with pytest.warns(DeprecationWarning, match=r"r2wrap\.schedule\.make_schedule"):
        from r2wrap.episodes import make_schedule as old
    assert old is make_schedule
