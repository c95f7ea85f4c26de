"""The paper's three learners and two sharing baselines (shared replay, parameter sharing),
as compositions of DQN, case memory and channel."""

from d2cbrl.learners.case_memory import (
    CaseMemory,
    DistributedCaseMemory,
    NoCaseMemory,
    SharedCaseMemory,
)
from d2cbrl.learners.learner import (
    Learner,
    make_dqn,
    make_learner,
    problem_size,
    run_env_spec,
    uses_channel,
)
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
    "make_dqn",
    "make_learner",
    "problem_size",
    "run_env_spec",
    "select_action",
    "uses_channel",
]
