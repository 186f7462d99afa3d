"""The MIMO fuzzy unit that tunes the sliding-surface slope and the control gain (docs/model.md).

Kept in parts, as scikit-fuzzy does: membership functions are pure functions
(:mod:`.membership`), the rules are data (:mod:`.rules`, Table 1), defuzzification is its own
function (:mod:`.defuzz`), and :mod:`.unit` puts them together on the fast path.
"""
from .defuzz import EmptyOutputSetError, centroid
from .membership import INPUT_HALF_WIDTH, INPUT_PEAKS, input_memberships, output_membership_functions, sat, trimf
from .rules import INPUT_TERMS, OUTPUT_TERMS, RULE_TABLE
from .unit import N_JOINTS, FuzzyParameters, FuzzyUnit

__all__ = ["INPUT_TERMS", "OUTPUT_TERMS", "RULE_TABLE", "INPUT_PEAKS", "INPUT_HALF_WIDTH", "N_JOINTS",
           "EmptyOutputSetError", "sat", "trimf", "input_memberships", "output_membership_functions",
           "centroid", "FuzzyParameters", "FuzzyUnit"]
