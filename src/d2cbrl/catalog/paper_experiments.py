"""The paper's four experiments (Section VI): each grid, its profiles and its report page.

==================  =====================================================  ===================
experiment          grid (paper profile)                                   paper artefacts
==================  =====================================================  ===================
``exp1-coords``     algo ∈ {idqn, dqn_sh_cbr, d2cbrl}; N=2, coords, 300 ep  table1, fig3a, fig3b
                    × 5 seeds = 15 runs
``exp1-nocoords``   same, no coords, 500 episodes; × 5 seeds = 15 runs      table2, fig4a, fig4b
``exp2``            algo ∈ {dqn_sh_cbr, d2cbrl} × δ⁰ ∈ {0, 0.3}; 500 ep     fig5a, fig5b
                    × 15 seeds = 60 runs
``exp3``            N ∈ {2,4,6,8} × G ∈ {10,…,25} × sharing ∈ {on, off};    fig6
                    300 ep × 15 seeds = 480 runs
==================  =====================================================  ===================

Profiles:

- ``paper``: docs/design.md#experiments exactly (the defaults of
  :class:`~d2cbrl.config.TrainConfig` are the paper's Section VI-A parameters).
- ``quick``: minutes on a laptop. Two seeds (three for Experiment 1, whose claims need three),
  fewer episodes, a smaller grid with the paper's obstacle density, a shorter horizon;
  ``shift_every`` shrinks with the episodes, and the ε decay is raised to the power paper-
  episodes-per-layout / quick-episodes-per-layout, so that ε reaches its floor at the same
  point of the first layout as in the paper (just before the first shift) — after a shift,
  every learner must adapt without fresh random exploration, as in the paper (timings:
  docs/results/quick-profile.md).
- ``smoke``: seconds, for tests: an 8×8-ish grid, a 5×5 view, a few episodes, one seed, a tiny
  replay.

Each experiment has its module — :mod:`.exp1`, :mod:`.exp2`, :mod:`.exp3` — holding its grid,
its profiles (shared ones in :mod:`.profiles`) and its page: the paper's tables and figures it
reproduces, the paper's numbers beside ours (:mod:`.paper`) and the claims of the paper's text
that the report tests (:class:`~.page.ClaimSpec`).
"""

from __future__ import annotations

from d2cbrl.catalog.exp1 import EXP1_COORDS, EXP1_NOCOORDS
from d2cbrl.catalog.exp2 import EXP2
from d2cbrl.catalog.exp3 import EXP3
from d2cbrl.catalog.grid import Experiment

__all__ = ["PAPER_EXPERIMENTS"]

#: The paper's four experiments, by id.
PAPER_EXPERIMENTS: dict[str, Experiment] = {
    e.name: e for e in (EXP1_COORDS, EXP1_NOCOORDS, EXP2, EXP3)
}
