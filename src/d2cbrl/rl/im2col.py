"""The batched Q-network's forward and backward for the update, as batched matmuls on
preallocated buffers (the same math as :class:`~d2cbrl.rl.network.BatchedQNetwork`).

Each 3×3 convolution is an im2col gather by a precomputed index followed by one batched
matmul over the N agents; the backward pass is written out layer by layer, so that

- no gradient is computed for the input views (they are data),
- every parameter gradient is written straight into that parameter's ``.grad`` buffer,
- no step allocates an activation, a column matrix or a gradient.

Activations are kept channel-first with the minibatch innermost, ``(N, C, H·W, B)``: then
the im2col rows are ``(c, kh, kw)`` (the conv weight's own flattening), the second conv's
output rows are ``(c, h, w)`` (the flattening the fully connected layer expects), and every
weight is used in its stored layout, without a copy or a permutation.
"""

from __future__ import annotations

import functools

import torch
from torch import Tensor

from d2cbrl.rl.network import (
    CONV1_CHANNELS,
    CONV2_CHANNELS,
    HIDDEN_UNITS,
    KERNEL_SIZE,
    BatchedQNetwork,
)

_TAPS = KERNEL_SIZE * KERNEL_SIZE


def _im2col_view(x: Tensor) -> Tensor:
    """(N, C, S, S, B) → its unpadded 3×3 patches as a strided view (N, C, 3, 3, O, O, B),
    ``O = S − 2``: element ``[n, c, kh, kw, i, j, b]`` is ``x[n, c, i + kh, j + kw, b]``."""
    n, c, s, _, b = x.shape
    o = s - KERNEL_SIZE + 1
    sn, sc, sh, sw, sb = x.stride()
    return x.as_strided((n, c, KERNEL_SIZE, KERNEL_SIZE, o, o, b), (sn, sc, sh, sw, sh, sw, sb))


def _relu_backward_(grad: Tensor, activation: Tensor) -> None:
    """grad ← grad · 1[activation > 0], in place (``activation`` is the ReLU's output)."""
    torch.ops.aten.threshold_backward.grad_input(grad, activation, 0, grad_input=grad)


class Im2colPass:
    """Forward (and, for the online network, backward) of ``net`` on minibatches of
    ``batch_size`` per agent. One instance per network: :meth:`forward` keeps the
    activations that :meth:`backward` needs, in buffers that the next forward overwrites."""

    def __init__(self, net: BatchedQNetwork, batch_size: int) -> None:
        self.net = net
        n, b, f, p = net.n_agents, batch_size, net.view_size, net.position_dim
        c = net.view_channels
        o1, o2 = f - KERNEL_SIZE + 1, f - 2 * (KERNEL_SIZE - 1)
        self.shape = (n, b, f, o1, o2)
        # The buffers take the network's dtype (float32 in training; bfloat16 in the benchmark)
        # and its device.
        weight = net.fc1_weight
        empty = functools.partial(torch.empty, dtype=weight.dtype, device=weight.device)
        self._view = empty(n, c, f * f, b)  # (N, C, F², B) 0/1 floats
        self._col1 = empty(n, c, _TAPS * o1 * o1, b)  # (N, C·9, O1²·B)
        self._h1 = empty(n, CONV1_CHANNELS, o1 * o1 * b)  # (N, 16, O1²·B) after ReLU
        self._col2 = empty(n, CONV1_CHANNELS, _TAPS * o2 * o2, b)  # (N, 16·9, O2²·B)
        self._h2 = empty(n, CONV2_CHANNELS, o2 * o2 * b)  # (N, 32, O2²·B) before ReLU
        features = CONV2_CHANNELS * o2 * o2 + p
        self._features = empty(n, features, b)  # (N, 800 + P, B): fc1's input, (c,h,w)
        self._h3 = empty(n, b, HIDDEN_UNITS)  # (N, B, 256) after ReLU
        self._q = empty(n, b, net.n_actions)  # (N, B, n_actions)
        self._grad_h3 = empty(n, b, HIDDEN_UNITS)
        self._grad_features = empty(n, features, b)
        self._grad_col2 = empty(n, CONV1_CHANNELS * _TAPS, o2 * o2 * b)
        self._grad_h1 = empty(n, CONV1_CHANNELS, o1, o1, b)
        self._grads: dict[str, Tensor] = {}  # the parameters' .grad, written in place

    @torch.no_grad()
    def forward(self, views: Tensor, positions: Tensor | None) -> Tensor:
        """``views`` (N, B, C, F, F) uint8 0/1, ``positions`` (N, B, P) normalised or None →
        Q-values (N, B, n_actions), a buffer that the next call overwrites."""
        net = self.net
        n, b, f, o1, o2 = self.shape
        c = net.view_channels
        view = self._view.view(n, c, f, f, b)
        view.copy_(views.permute(0, 2, 3, 4, 1))  # to (N, C, H, W, B), as floats
        self._col1.view(n, c, KERNEL_SIZE, KERNEL_SIZE, o1, o1, b).copy_(_im2col_view(view))
        col1 = self._col1.view(n, c * _TAPS, o1 * o1 * b)
        w1 = net.conv1_weight.view(n, CONV1_CHANNELS, c * _TAPS)
        b1 = net.conv1_bias.view(n, CONV1_CHANNELS, 1)
        torch.baddbmm(b1, w1, col1, out=self._h1).clamp_min_(0)  # conv1 + ReLU

        h1 = self._h1.view(n, CONV1_CHANNELS, o1, o1, b)
        self._col2.view(n, CONV1_CHANNELS, KERNEL_SIZE, KERNEL_SIZE, o2, o2, b).copy_(
            _im2col_view(h1)
        )
        col2 = self._col2.view(n, CONV1_CHANNELS * _TAPS, o2 * o2 * b)
        w2 = net.conv2_weight.view(n, CONV2_CHANNELS, CONV1_CHANNELS * _TAPS)
        b2 = net.conv2_bias.view(n, CONV2_CHANNELS, 1)
        torch.baddbmm(b2, w2, col2, out=self._h2)  # conv2, before its ReLU
        conv_out = self._features[:, : CONV2_CHANNELS * o2 * o2].view(self._h2.shape)
        torch.clamp_min(self._h2, 0, out=conv_out)
        if positions is not None:
            self._features[:, CONV2_CHANNELS * o2 * o2 :].copy_(positions.transpose(1, 2))

        features = self._features.transpose(1, 2)  # (N, B, 800 + P)
        torch.baddbmm(net.fc1_bias, features, net.fc1_weight, out=self._h3).clamp_min_(0)
        return torch.baddbmm(net.fc2_bias, self._h3, net.fc2_weight, out=self._q)

    @torch.no_grad()
    def backward(self, grad_q: Tensor) -> None:
        """Given ∂L/∂Q (N, B, n_actions) for the last :meth:`forward`, write ∂L/∂θ into every
        parameter's ``.grad`` (allocated once, then overwritten)."""
        net = self.net
        n, b, _, o1, o2 = self.shape
        grads = self._grads
        for name, param in net.named_parameters():  # allocated once; reattached if unset
            if name not in grads:  # a .grad that is already there is kept (DQNPool's)
                grads[name] = torch.zeros_like(param) if param.grad is None else param.grad
            if param.grad is not grads[name]:
                param.grad = grads[name]

        torch.bmm(self._h3.transpose(1, 2), grad_q, out=grads["fc2_weight"])
        torch.sum(grad_q, dim=1, keepdim=True, out=grads["fc2_bias"])
        torch.bmm(grad_q, net.fc2_weight.transpose(1, 2), out=self._grad_h3)
        _relu_backward_(self._grad_h3, self._h3)

        torch.bmm(self._features, self._grad_h3, out=grads["fc1_weight"])
        torch.sum(self._grad_h3, dim=1, keepdim=True, out=grads["fc1_bias"])
        torch.bmm(net.fc1_weight, self._grad_h3.transpose(1, 2), out=self._grad_features)
        conv_rows = CONV2_CHANNELS * o2 * o2
        grad_h2 = self._grad_features[:, :conv_rows].view(self._h2.shape)  # (N, 32, O2²·B)
        _relu_backward_(grad_h2, self._features[:, :conv_rows].view(self._h2.shape))

        col2 = self._col2.view(n, CONV1_CHANNELS * _TAPS, o2 * o2 * b)
        w2_grad = grads["conv2_weight"].view(n, CONV2_CHANNELS, CONV1_CHANNELS * _TAPS)
        torch.bmm(grad_h2, col2.transpose(1, 2), out=w2_grad)
        torch.sum(grad_h2, dim=2, out=grads["conv2_bias"].view(n, CONV2_CHANNELS))
        w2 = net.conv2_weight.view(n, CONV2_CHANNELS, CONV1_CHANNELS * _TAPS)
        torch.bmm(w2.transpose(1, 2), grad_h2, out=self._grad_col2)
        # col2im: every tap's column block adds back onto the input positions it read.
        taps = self._grad_col2.view(n, CONV1_CHANNELS, KERNEL_SIZE, KERNEL_SIZE, o2, o2, b)
        patches = _im2col_view(self._grad_h1.zero_())
        for kh in range(KERNEL_SIZE):  # taps overlap in the input: add one tap at a time
            for kw in range(KERNEL_SIZE):
                patches[:, :, kh, kw].add_(taps[:, :, kh, kw])
        grad_h1 = self._grad_h1.view(n, CONV1_CHANNELS, o1 * o1 * b)
        _relu_backward_(grad_h1, self._h1)

        c = net.view_channels
        col1 = self._col1.view(n, c * _TAPS, o1 * o1 * b)
        w1_grad = grads["conv1_weight"].view(n, CONV1_CHANNELS, c * _TAPS)
        torch.bmm(grad_h1, col1.transpose(1, 2), out=w1_grad)
        torch.sum(grad_h1, dim=2, out=grads["conv1_bias"].view(n, CONV1_CHANNELS))
