"""What an operator must never read in an error: the validator's own phrasing or a field's
internal name (issue: every error in the operator's words)."""

from __future__ import annotations

import re

#: pydantic's phrasing, and internal names: snake_case with a unit suffix (h_max_m, nu_ref_mps)
#: or the schema's other compound names.
_NOT_WORDS = re.compile(
    r"Input should|Value error|\b[a-z]+(?:_[a-z0-9]+)*_(?:m|mps|mps2|s)\b|"
    r"\b(?:edge_weights|body_radius|safety_clearance|nu_ref|geo_origin|initial_paths|"
    r"role_weights|cost_model)\b"
)


def not_in_operator_words(message: str) -> str | None:
    """The first part of ``message`` that is not in the operator's words (None: it is)."""
    m = _NOT_WORDS.search(message)
    return m.group(0) if m else None
