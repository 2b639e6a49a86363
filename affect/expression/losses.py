"""The DDPG losses of one minibatch and their gradients, written out without autograd.

The networks are tiny (a few thousand weights, minibatches of 128), so an autograd graph
costs more than the arithmetic: recording some forty nodes and running them back takes about
twice the time of the forward pass. The gradients of these two fixed architectures are short
enough to write out, with the same kernels autograd would call (``silu_backward``,
``tanh_backward``, matrix products); ``tests/affect/expression/test_ddpg.py`` checks them against
autograd.

The losses are the ones :meth:`affect.expression.ddpg.DDPG.update` documents: the critic's mean
squared error against the target, and the actor's ``-Q(mood, actor(mood))`` through the critic
as it is before the step (no gradient reaches the critic from it) plus the pre-tanh penalty.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

import torch
from torch import nn
from torch.nn import functional as F

from affect.expression.policies import ACTIVATIONS, Actor, Critic

__all__ = ["ACTIVATION_GRADS", "losses_and_grads"]

_aten = torch.ops.aten

ACTIVATION_GRADS: Final[
    dict[str, Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]]
] = {
    "silu": lambda g, x, y: _aten.silu_backward(g, x),
    "elu": lambda g, x, y: _aten.elu_backward(g, 1.0, 1.0, 1.0, False, x),
    "tanh": lambda g, x, y: _aten.tanh_backward(g, y),
    "relu": lambda g, x, y: _aten.threshold_backward(g, y, 0),
}
"""``(gradient of the output, input, output) -> gradient of the input`` of each activation."""


def _set_grads(layer: nn.Linear, grad_out: torch.Tensor, inputs: torch.Tensor) -> None:
    layer.weight.grad = grad_out.t() @ inputs
    layer.bias.grad = grad_out.sum(0)


@torch.no_grad()
def losses_and_grads(
    actor: Actor,
    critic: Critic,
    activation: str,
    moods: torch.Tensor,
    actions: torch.Tensor,
    targets: torch.Tensor,
    preactivation_l2: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Both losses of one minibatch; sets every parameter's ``.grad`` to their sum's gradient.

    Args:
        actor: the actor (its parameters get the actor loss's gradient).
        critic: the critic (its parameters get the critic loss's gradient only).
        activation: the hidden activation of both networks (a key of ``ACTIVATIONS``).
        moods: (B, 5) moods of the minibatch.
        actions: (B, 16) codes that were shown.
        targets: (B,) the critic's targets (the rewards when the discount is 0).
        preactivation_l2: weight of the penalty on the actor's squared pre-tanh values.

    Returns:
        (critic loss, actor loss), scalars.
    """
    act, act_grad = ACTIVATIONS[activation], ACTIVATION_GRADS[activation]
    batch = moods.shape[0]
    cm, ca, cj, cq = critic.mood, critic.action, critic.joint, critic.q
    units = cm.out_features

    # Critic on the stored codes.
    hm_pre = F.linear(moods, cm.weight, cm.bias)
    hm = act(hm_pre)
    ha_pre = F.linear(actions, ca.weight, ca.bias)
    ha = act(ha_pre)
    h = torch.cat([hm, ha], dim=-1)
    j_pre = F.linear(h, cj.weight, cj.bias)
    j = act(j_pre)
    diff = F.linear(j, cq.weight, cq.bias).squeeze(-1) - targets
    critic_loss = torch.mean(diff**2)

    # Actor, then the critic on its codes (the mood features are the critic pass's).
    hidden, out = actor.layers()
    w2 = torch.block_diag(*[layer.weight for layer in out])
    g_pre = F.linear(
        moods,
        torch.cat([layer.weight for layer in hidden]),
        torch.cat([layer.bias for layer in hidden]),
    )
    g = act(g_pre)
    z_branches = F.linear(g, w2, torch.cat([layer.bias for layer in out]))
    z = z_branches if actor.identity_order else z_branches.index_select(-1, actor.code_order)
    code = torch.tanh(z)
    ha2_pre = F.linear(code, ca.weight, ca.bias)
    ha2 = act(ha2_pre)
    j2_pre = F.linear(torch.cat([hm, ha2], dim=-1), cj.weight, cj.bias)
    j2 = act(j2_pre)
    actor_loss = -F.linear(j2, cq.weight, cq.bias).mean()
    if preactivation_l2 > 0:
        actor_loss = actor_loss + preactivation_l2 * (z * z).mean()

    # Critic gradients: d mean(diff^2) / dq = 2 diff / B.
    dq = (2.0 / batch) * diff
    _set_grads(cq, dq[:, None], j)
    dj_pre = act_grad(dq[:, None] * cq.weight, j_pre, j)
    _set_grads(cj, dj_pre, h)
    dh = dj_pre @ cj.weight
    _set_grads(cm, act_grad(dh[:, :units], hm_pre, hm), moods)
    _set_grads(ca, act_grad(dh[:, units:], ha_pre, ha), actions)

    # Actor gradients through the frozen critic: d(-mean q) / dq = -1 / B.
    dj2 = ((-1.0 / batch) * cq.weight).expand_as(j2_pre)
    dj2_pre = act_grad(dj2, j2_pre, j2)
    dha2_pre = act_grad(dj2_pre @ cj.weight[:, units:], ha2_pre, ha2)
    dz = _aten.tanh_backward(dha2_pre @ ca.weight, code)
    if preactivation_l2 > 0:
        dz = dz + (2.0 * preactivation_l2 / z.numel()) * z
    if not actor.identity_order:  # back from code order to the branches' order
        dz = dz.index_select(-1, torch.argsort(actor.code_order))
    dg_pre = act_grad(dz @ w2, g_pre, g)
    dw1, db1 = dg_pre.t() @ moods, dg_pre.sum(0)
    # One product for the block-diagonal output weights, as autograd's block_diag backward
    # takes it: each branch's gradient is its diagonal block.
    dw2, db2 = dz.t() @ g, dz.sum(0)
    row, col = 0, 0
    for hid, lin in zip(hidden, out, strict=True):
        n_hidden, n_out = hid.out_features, lin.out_features
        hid.weight.grad = dw1[col : col + n_hidden]
        hid.bias.grad = db1[col : col + n_hidden]
        lin.weight.grad = dw2[row : row + n_out, col : col + n_hidden].contiguous()
        lin.bias.grad = db2[row : row + n_out]
        row, col = row + n_out, col + n_hidden
    return critic_loss, actor_loss
