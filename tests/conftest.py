"""Shared fixtures (helpers live in tests/helpers.py)."""

from __future__ import annotations

import pytest

from planner import GraspAnalysis, load_hand
from tests.helpers import CYLINDER, SOFT


@pytest.fixture(scope="session")
def paper_hand():
    return load_hand("paper-2f")


@pytest.fixture(scope="session")
def soft_cylinder():
    """The Allegro cylinder with soft fingers (both models, γ = 10 mm) at three poses."""
    out = {}
    for contact in SOFT:
        hand = load_hand(CYLINDER, contact=contact)
        out[contact] = [GraspAnalysis.at(hand, p, o, gravity=g) for p, o, g in (
            ((0.09, 0.005, 0.01), None, "down"),
            ((0.092, 0.008, 0.012), (1.62, 0.05, 0.08), "none"),
            ((0.089, 0.003, 0.009), (1.55, -0.04, 0.1), (3.0, -2.0, -9.0)))]
    return out
