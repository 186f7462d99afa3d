"""A tiny plain library for the adapter tests, standing in for plant/ and controller/.

Version 1: a first-order lag with optional noise. tests/fmus/demolib_v2 holds another package
of the same name, so that two FMUs in one process embed different ``demolib`` copies.
"""
from .lag import Lag, StepFailed

VERSION = 1

__all__ = ["Lag", "StepFailed", "VERSION"]
