"""The three learners of the paper as compositions of DQN, case memory and channel."""

from d2cbrl.learners.case_memory import (
    CaseMemory,
    DistributedCaseMemory,
    NoCaseMemory,
    SharedCaseMemory,
)
from d2cbrl.learners.learner import Learner, make_learner, problem_size
from d2cbrl.learners.selection import Branch, Choice, decay_epsilon, select_action

__all__ = [
    "Branch",
    "CaseMemory",
    "Choice",
    "DistributedCaseMemory",
    "Learner",
    "NoCaseMemory",
    "SharedCaseMemory",
    "decay_epsilon",
    "make_learner",
    "problem_size",
    "select_action",
]
