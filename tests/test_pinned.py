"""Every pinned result (tests/pinned_cases.py) equals, bit for bit, the one recorded in
tests/data/pinned_results.json by scripts/pin_results.py before the last refactoring: a change of
structure must not change a number."""

from __future__ import annotations

import json
from pathlib import Path

import pinned_cases
import pytest

PINNED = json.loads(
    (Path(__file__).parent / "data" / "pinned_results.json").read_text(encoding="utf-8")
)["cases"]
CASES = dict(pinned_cases.cases())


def test_every_pinned_case_is_computed() -> None:
    assert sorted(CASES) == sorted(PINNED)


@pytest.mark.parametrize("name", sorted(PINNED))
def test_bit_for_bit(name: str) -> None:
    assert pinned_cases.digest(CASES[name]()) == PINNED[name], name
