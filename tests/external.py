"""Tests that need a tool from outside the project: skip where it is missing, fail in CI.

CI installs every tool the tests need (``make test``, .ci/run, which sets ``CI``), the C compiler
among them, so there a missing one is a broken set-up, not a reason to pass silently.
"""
from __future__ import annotations

import importlib
import os

import pytest


def require_or_skip(reason: str):
    """Skip the test for a missing external tool; in CI (``CI`` set) fail instead."""
    if os.environ.get("CI"):
        pytest.fail(f"CI: {reason}", pytrace=False)
    pytest.skip(reason)


def skip_without_compiler(reason: str):
    """Skip a test that needs native code this platform cannot build (not 64-bit Linux or
    Windows); where it could, a missing C compiler skips it too, but fails it in CI."""
    from fmus.packaging.native import native_supported
    if native_supported():
        require_or_skip(reason)
    pytest.skip(reason)


def import_or_skip(module: str, why: str):
    """The module ``module``, or skip (fail in CI) if it is not installed."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError:
        require_or_skip(f"{module} is not installed ({why})")
