"""Shared fixtures (helpers live in tests/helpers.py)."""

from __future__ import annotations

import pytest

from planner import load_hand


@pytest.fixture(scope="session")
def paper_hand():
    return load_hand("paper-2f")
