"""Case-based reasoning (paper Section V-A): cases, temporary memories, the case base.

numpy only. The paper's rules are the pure functions of :mod:`d2cbrl.cbr.rules`
(Eq. 4 Retrieve, Eq. 6 Revise, Eq. 7 and the Retain filter); :class:`CaseBase` is the
storage that applies them quickly.
"""

from d2cbrl.cbr.case import CASE_FIELD_BYTES, Case, case_bytes, make_problem, problem_bytes
from d2cbrl.cbr.case_base import ADDED, IGNORED, REPLACED, CaseBase
from d2cbrl.cbr.interference import (
    Interference,
    distributed_interference,
    no_interference,
    shared_base_interference,
)
from d2cbrl.cbr.rules import (
    TRUST_DECIMALS,
    bounded_mask,
    exact_case_index,
    merge_temporary,
    nearest_case_index,
    replaces_existing,
    retained_mask,
    revise_trust,
)
from d2cbrl.cbr.temporary import OthersTCB, OwnTCB, loop_erased

__all__ = [
    "ADDED",
    "CASE_FIELD_BYTES",
    "IGNORED",
    "REPLACED",
    "TRUST_DECIMALS",
    "Case",
    "CaseBase",
    "Interference",
    "OthersTCB",
    "OwnTCB",
    "bounded_mask",
    "case_bytes",
    "distributed_interference",
    "exact_case_index",
    "loop_erased",
    "make_problem",
    "merge_temporary",
    "nearest_case_index",
    "no_interference",
    "problem_bytes",
    "replaces_existing",
    "retained_mask",
    "revise_trust",
    "shared_base_interference",
]
