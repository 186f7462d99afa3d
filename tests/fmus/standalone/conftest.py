"""Fixtures of the standalone runtime's tests: wine with a prefix of its own, once per session."""
from __future__ import annotations

import pytest

from ctools import Wine


@pytest.fixture(scope="session")
def wine(tmp_path_factory) -> Wine:
    """wine64 with a temporary prefix (created at its first run) for the whole session."""
    return Wine(tmp_path_factory.mktemp("wineprefix"))
