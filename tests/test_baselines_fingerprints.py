"""Every learner's learning run gives, bit for bit, the result recorded for it (same seed, CPU).

The recorded values are in ``tests/data/baseline_fingerprints.json`` (``tests/_fingerprints.py``
writes them and says how). A bit-exact hash holds only for the library versions and CPU kernels it
was recorded with; elsewhere these tests skip and say why.
"""

from __future__ import annotations

import json

import pytest

from tests._fingerprints import DATA, machine, run_metaworld, run_toy

RECORDED = json.loads(DATA.read_text())


def _same_machine() -> None:
    here, there = machine(), RECORDED["machine"]
    if here != there:
        pytest.skip(f"fingerprints were recorded on {there}, this is {here}: a bit-exact hash cannot match")


@pytest.mark.parametrize("name", sorted(RECORDED["toy"]))
def test_toy_learning_run_matches_its_recorded_fingerprint(name: str) -> None:
    _same_machine()
    rec = RECORDED["toy"][name]
    got = run_toy(rec["method"], rec["hyper"], rec["steps"])
    assert got == rec["fingerprint"], f"{name}: {rec['method']} with {rec['hyper']} no longer learns the same"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RECORDED["metaworld"]))
def test_button_press_learning_run_matches_its_recorded_fingerprint(name: str) -> None:
    pytest.importorskip("metaworld")
    _same_machine()
    rec = RECORDED["metaworld"][name]
    got = run_metaworld(rec["method"], rec["hyper"], rec["steps"])
    assert got == rec["fingerprint"], f"{name}: {rec['method']} with {rec['hyper']} no longer learns the same"
