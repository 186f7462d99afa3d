"""The rule base of the MIMO fuzzy unit as data: the linguistic terms and Table 1 of the paper.

A test compares :data:`RULE_TABLE` with the paper's Table 1 cell by cell.
"""
from __future__ import annotations

INPUT_TERMS: tuple[str, ...] = ("NB", "NS", "Z", "PS", "PB")
OUTPUT_TERMS: tuple[str, ...] = ("VS", "S", "M", "B", "VB")

#: Table 1 of the paper. ``RULE_TABLE[i][j]`` is the consequent ``(lambda_term, Gamma_term)`` of
#: the rule "if e is INPUT_TERMS[i] and de is INPUT_TERMS[j]". Rows: e; columns: de.
RULE_TABLE: tuple[tuple[tuple[str, str], ...], ...] = (
    # de:  NB           NS           Z             PS           PB
    (("M", "M"), ("S", "B"), ("VS", "VB"), ("S", "B"), ("M", "M")),   # e = NB
    (("B", "S"), ("M", "M"), ("S", "B"), ("M", "M"), ("B", "S")),     # e = NS
    (("VB", "VS"), ("B", "S"), ("M", "M"), ("B", "S"), ("VB", "VS")),  # e = Z
    (("B", "S"), ("M", "M"), ("S", "B"), ("M", "M"), ("B", "S")),     # e = PS
    (("M", "M"), ("S", "B"), ("VS", "VB"), ("S", "B"), ("M", "M")),   # e = PB
)
