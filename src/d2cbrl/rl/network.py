"""The per-agent Q-network (docs/design.md#dqn), and the same N networks stacked into one
computation.

One agent's network (:class:`QNetwork`, plain torch layers, applied in this order)::

    view (C, F, F) 0/1 ─ conv 3×3 C→16 ─ ReLU ─ conv 3×3 16→32 ─ ReLU ─ flatten (32·(F−4)², C,H,W)
                       ─ [concat normalised position] ─ FC 256 ─ ReLU ─ FC A → Q(s, ·)

The view's channels C and the number of actions A are the environment's (read from its spaces,
:func:`d2cbrl.env.env_spec`): C = 4 and A = 4 on ShiftGrid, the paper's world.

:class:`BatchedQNetwork` holds the N agents' weights stacked along a leading agent dimension and
evaluates all of them at once: grouped convolutions (``groups=N`` over an input of N·C channels)
and batched matmuls (``torch.baddbmm``) for the fully connected layers. Agent ``i``'s weights only
ever meet agent ``i``'s inputs, so each agent's outputs and gradients are exactly those of its own
:class:`QNetwork` (``agent_module(i)`` returns that network; the tests hold the two equal).
Its ``forward`` (autograd, grouped convolutions) serves acting and the tests; the update runs
the same math as :class:`~d2cbrl.rl.im2col.Im2colPass`.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

CONV1_CHANNELS = 16
CONV2_CHANNELS = 32
HIDDEN_UNITS = 256
KERNEL_SIZE = 3
MIN_VIEW_SIZE = 5  # two unpadded 3×3 convolutions need F ≥ 5 to leave one pixel


def conv_features(view_size: int) -> int:
    """Length of the flattened conv output: 32 channels × (F − 4)² (800 for F = 9)."""
    return CONV2_CHANNELS * (view_size - 2 * (KERNEL_SIZE - 1)) ** 2


def normalise_position(position: np.ndarray, high: tuple[int, int]) -> np.ndarray:
    """Raw ``(…, 2)`` grid coordinates → the network's position input in [0, 1], per axis:
    ``(row / (rows − 1), col / (cols − 1))`` for ``high = (rows − 1, cols − 1)`` (on a square
    G×G grid: ``position / (G − 1)``)."""
    return np.asarray(position, dtype=np.float32) / np.asarray(high, dtype=np.float32)


def default_init_(weight: Tensor, bias: Tensor, generator: torch.Generator) -> None:
    """PyTorch's default ``nn.Conv2d`` / ``nn.Linear`` initialisation, drawn from ``generator``.

    Weight ~ ``kaiming_uniform_(a=√5)``, bias ~ U(±1/√fan_in): the distributions a reader of
    any PyTorch DQN expects, without touching the global torch RNG.
    """
    fan_in = weight[0].numel()  # in_features (Linear) or in_channels·kh·kw (Conv2d)
    with torch.no_grad():
        nn.init.kaiming_uniform_(weight, a=math.sqrt(5), generator=generator)
        bound = 1.0 / math.sqrt(fan_in)
        nn.init.uniform_(bias, -bound, bound, generator=generator)


def _check_sizes(view_size: int, view_channels: int, position_dim: int, n_actions: int) -> None:
    """ValueError naming the first size the network cannot be built with."""
    if isinstance(view_size, bool) or not isinstance(view_size, int) or view_size < MIN_VIEW_SIZE:
        raise ValueError(f"view_size must be an integer >= {MIN_VIEW_SIZE}, got {view_size!r}")
    if isinstance(view_channels, bool) or not isinstance(view_channels, int) or view_channels < 1:
        raise ValueError(f"view_channels must be an integer >= 1, got {view_channels!r}")
    if isinstance(position_dim, bool) or not isinstance(position_dim, int) or position_dim < 0:
        raise ValueError(f"position_dim must be an integer >= 0, got {position_dim!r}")
    if isinstance(n_actions, bool) or not isinstance(n_actions, int) or n_actions < 1:
        raise ValueError(f"n_actions must be an integer >= 1, got {n_actions!r}")


class QNetwork(nn.Module):
    """One agent's Q-network (docs/design.md#dqn) from ordinary torch layers.

    The reference the batched network is tested against, and what a CleanRL-style
    implementation would write. With a ``generator`` the layers get PyTorch's default
    initialisation drawn from it; without one they start at zero (to be overwritten by
    ``load_state_dict``), so the global torch RNG is never used.
    """

    def __init__(
        self,
        view_size: int,
        *,
        view_channels: int,
        n_actions: int,
        position_dim: int = 0,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        _check_sizes(view_size, view_channels, position_dim, n_actions)
        self.view_size = view_size
        self.view_channels = view_channels
        self.position_dim = position_dim
        # skip_init: build on the meta device, so no default init draws from the global RNG.
        self.conv1 = nn.utils.skip_init(nn.Conv2d, view_channels, CONV1_CHANNELS, KERNEL_SIZE)
        self.conv2 = nn.utils.skip_init(nn.Conv2d, CONV1_CHANNELS, CONV2_CHANNELS, KERNEL_SIZE)
        fc_in = conv_features(view_size) + position_dim
        self.fc1 = nn.utils.skip_init(nn.Linear, fc_in, HIDDEN_UNITS)
        self.fc2 = nn.utils.skip_init(nn.Linear, HIDDEN_UNITS, n_actions)
        for layer in (self.conv1, self.conv2, self.fc1, self.fc2):  # the init draw order
            if generator is None:
                with torch.no_grad():
                    layer.weight.zero_()
                    layer.bias.zero_()
            else:
                default_init_(layer.weight, layer.bias, generator)

    def forward(self, view: Tensor, position: Tensor | None = None) -> Tensor:
        """``view`` (B, C, F, F) float, ``position`` (B, 2) normalised or None → (B, n_actions)."""
        h = F.relu(self.conv1(view))  # (B, 16, F−2, F−2)
        h = F.relu(self.conv2(h))  # (B, 32, F−4, F−4)
        h = h.flatten(1)  # (B, 32·(F−4)²), C,H,W order
        if self.position_dim:
            if position is None:
                raise ValueError("position is required: this network was built with position_dim")
            h = torch.cat([h, position], dim=1)
        return self.fc2(F.relu(self.fc1(h)))  # (B, n_actions)


class BatchedQNetwork(nn.Module):
    """N agents' Q-networks (each a :class:`QNetwork`) evaluated as one computation.

    Parameters are stacked per agent. The conv weights are stored as grouped-conv weights
    ``(N·C_out, C_in, 3, 3)``; the fully connected weights as ``(N, in, out)`` — the transpose of
    ``nn.Linear``'s layout — so that ``baddbmm(bias, x, W)`` needs no transpose and autograd's
    weight gradient already has the parameter's layout (no copy when it is accumulated).
    Agent ``i``'s initial weights are those of the ``i``-th :class:`QNetwork` built from
    ``generator`` (agents are drawn one after another).
    """

    def __init__(
        self,
        n_agents: int,
        view_size: int,
        *,
        view_channels: int,
        n_actions: int,
        position_dim: int = 0,
        generator: torch.Generator,
    ) -> None:
        super().__init__()
        if isinstance(n_agents, bool) or not isinstance(n_agents, int) or n_agents < 1:
            raise ValueError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        _check_sizes(view_size, view_channels, position_dim, n_actions)
        if not isinstance(generator, torch.Generator):
            raise ValueError(f"generator must be a torch.Generator, got {generator!r}")
        self.n_agents = n_agents
        self.view_size = view_size
        self.view_channels = view_channels
        self.position_dim = position_dim
        self.n_actions = n_actions
        n, k, fc_in = n_agents, KERNEL_SIZE, conv_features(view_size) + position_dim

        def stacked(*shape: int) -> nn.Parameter:
            return nn.Parameter(torch.zeros(*shape))

        self.conv1_weight = stacked(n * CONV1_CHANNELS, view_channels, k, k)
        self.conv1_bias = stacked(n * CONV1_CHANNELS)
        self.conv2_weight = stacked(n * CONV2_CHANNELS, CONV1_CHANNELS, k, k)
        self.conv2_bias = stacked(n * CONV2_CHANNELS)
        self.fc1_weight = stacked(n, fc_in, HIDDEN_UNITS)
        self.fc1_bias = stacked(n, 1, HIDDEN_UNITS)
        self.fc2_weight = stacked(n, HIDDEN_UNITS, n_actions)
        self.fc2_bias = stacked(n, 1, n_actions)
        with torch.no_grad():
            for i in range(n):  # init only: the per-agent loop never runs in forward/update
                single = self._single(generator).state_dict()
                for name, stacked_view in self._agent_views(i).items():
                    stacked_view.copy_(single[name])

    def _single(self, generator: torch.Generator | None) -> QNetwork:
        return QNetwork(
            self.view_size,
            view_channels=self.view_channels,
            position_dim=self.position_dim,
            n_actions=self.n_actions,
            generator=generator,
        )

    def _agent_views(self, i: int) -> dict[str, Tensor]:
        """Agent ``i``'s parameters as views into the stacked tensors, named and shaped as in
        :class:`QNetwork`'s ``state_dict`` (the one place the two layouts are related)."""
        c1 = slice(i * CONV1_CHANNELS, (i + 1) * CONV1_CHANNELS)
        c2 = slice(i * CONV2_CHANNELS, (i + 1) * CONV2_CHANNELS)
        return {
            "conv1.weight": self.conv1_weight[c1],
            "conv1.bias": self.conv1_bias[c1],
            "conv2.weight": self.conv2_weight[c2],
            "conv2.bias": self.conv2_bias[c2],
            "fc1.weight": self.fc1_weight[i].T,
            "fc1.bias": self.fc1_bias[i, 0],
            "fc2.weight": self.fc2_weight[i].T,
            "fc2.bias": self.fc2_bias[i, 0],
        }

    def agent_module(self, i: int) -> QNetwork:
        """A standalone :class:`QNetwork` holding a copy of agent ``i``'s current weights."""
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < self.n_agents:
            raise ValueError(f"agent index i must be in [0, {self.n_agents}), got {i!r}")
        single = self._single(generator=None)
        with torch.no_grad():
            single.load_state_dict({k: v.detach() for k, v in self._agent_views(i).items()})
        return single

    def forward(self, views: Tensor, positions: Tensor | None) -> Tensor:
        """``views`` (N, B, C, F, F) float, ``positions`` (N, B, 2) normalised or None
        → Q-values (N, B, n_actions)."""
        n, f = self.n_agents, self.view_size
        b = views.shape[1]
        x = views.transpose(0, 1).reshape(b, n * self.view_channels, f, f)  # (B, N·C, F, F)
        h = F.relu(F.conv2d(x, self.conv1_weight, self.conv1_bias, groups=n))  # (B, N·16, F−2, F−2)
        h = F.relu(F.conv2d(h, self.conv2_weight, self.conv2_bias, groups=n))  # (B, N·32, F−4, F−4)
        h = h.reshape(b, n, -1).transpose(0, 1)  # (N, B, 32·(F−4)²), each agent's in C,H,W order
        if positions is not None:
            h = torch.cat([h, positions], dim=2)  # (N, B, 32·(F−4)² + 2)
        h = F.relu(torch.baddbmm(self.fc1_bias, h, self.fc1_weight))  # (N, B, 256)
        return torch.baddbmm(self.fc2_bias, h, self.fc2_weight)  # (N, B, n_actions)
