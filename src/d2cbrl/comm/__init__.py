"""Communication between agents (paper Section V-C, Eqs. 8–9): the broadcast `Channel`.

numpy only, and independent of :mod:`d2cbrl.cbr` (the channel is generic over cases).
"""

from d2cbrl.comm.channel import Channel, RankedCase, apply_case_budget, delivery_step, in_range

__all__ = ["Channel", "RankedCase", "apply_case_budget", "delivery_step", "in_range"]
