"""Shared fixtures. Human assets come from ../shared/data/humans (never committed);
set POINTLIFT_HUMANS to use another copy."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
HUMANS = Path(os.environ.get("POINTLIFT_HUMANS", REPO.parent / "shared" / "data" / "humans"))


@pytest.fixture(scope="session")
def humans() -> Path:
    if not HUMANS.exists():
        pytest.fail(f"human assets not found at {HUMANS} (set POINTLIFT_HUMANS)")
    return HUMANS
