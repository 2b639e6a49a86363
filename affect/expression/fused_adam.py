"""One step of a fused ``torch.optim.Adam``, calling its kernel without the per-step bookkeeping.

``Adam.step`` on a handful of tiny tensors spends most of its time in Python: re-collecting
every parameter's state, grouping tensors by device and dtype, profiler hooks. For a fixed set
of CPU parameters that never changes, the result is exactly the two calls this module makes
(the step counters' increment and ``torch._fused_adam_``, with the same arguments
``torch.optim.adam._fused_adam`` passes), on the optimizer's own state tensors, so
``optimizer.state_dict()`` and checkpoints are unchanged. Anything else (first step, other
options, hooks, a torch without the kernel) goes through ``optimizer.step()``.
"""

from __future__ import annotations

from typing import Any, cast

import torch
from torch.optim import optimizer as _optim

__all__ = ["FusedAdamStep"]

_Group = tuple[
    dict[str, Any], list[torch.Tensor], list[torch.Tensor], list[torch.Tensor], torch.Tensor
]
"""A param group with its state tensors: (group, exp_avgs, exp_avg_sqs, steps, step vector)."""


class FusedAdamStep:
    """Steps ``optimizer`` (a ``torch.optim.Adam(..., fused=True)``) as its own ``step()`` would.

    Args:
        optimizer: the optimizer whose state is used and updated in place.
    """

    def __init__(self, optimizer: torch.optim.Adam) -> None:
        self.optimizer = optimizer
        self._groups: list[_Group] | None = None

    def _direct_ok(self) -> bool:
        opt = self.optimizer
        hooks = (
            opt._optimizer_step_pre_hooks,
            opt._optimizer_step_post_hooks,
            _optim._global_optimizer_pre_hooks,
            _optim._global_optimizer_post_hooks,
        )
        if not hasattr(torch, "_fused_adam_") or any(hooks):
            return False
        for g in opt.param_groups:
            if not g.get("fused") or g["amsgrad"] or g["capturable"] or g["differentiable"]:
                return False
            if g.get("decoupled_weight_decay", False):
                return False
            if not all(isinstance(x, float) for x in (g["lr"], *g["betas"])):
                return False
            for p in g["params"]:
                if p.device.type != "cpu" or p.dtype != torch.float32:
                    return False
                if "exp_avg" not in opt.state.get(p, {}):
                    return False
        return True

    def _build(self) -> list[_Group]:
        groups = []
        for g in self.optimizer.param_groups:
            states = [self.optimizer.state[p] for p in g["params"]]
            # The step counters become views of one vector, so that one add_ counts them all
            # (a foreach add over 0-d CPU tensors costs a dispatch per tensor). Each is still
            # its own element, so optimizer.step() and state_dict() see the same values.
            counts = torch.stack([st["step"] for st in states])
            for i, st in enumerate(states):
                st["step"] = counts[i]
            exp_avgs = [st["exp_avg"] for st in states]
            exp_avg_sqs = [st["exp_avg_sq"] for st in states]
            groups.append((g, exp_avgs, exp_avg_sqs, [st["step"] for st in states], counts))
        return groups

    def _stale(self, groups: list[_Group]) -> bool:
        # load_state_dict replaces the state tensors; one lookup per group notices it.
        for g, exp_avgs, *_ in groups:
            if self.optimizer.state.get(g["params"][0], {}).get("exp_avg") is not exp_avgs[0]:
                return True
        return False

    def step(self) -> None:
        """One Adam step on the parameters' current ``.grad`` (every one must have one)."""
        if self._groups is None or self._stale(self._groups):
            self._groups = self._build() if self._direct_ok() else None
        grads = [[p.grad for p in g["params"]] for g, *_ in self._groups or ()]
        if self._groups is None or any(x is None for gs in grads for x in gs):
            self.optimizer.step()  # the first step creates the state; or other options
            return
        for (g, exp_avgs, exp_avg_sqs, steps, counts), group_grads in zip(
            self._groups, grads, strict=True
        ):
            beta1, beta2 = g["betas"]
            counts.add_(1)  # every element of `steps`
            torch._fused_adam_(
                g["params"],
                cast(list[torch.Tensor], group_grads),
                exp_avgs,
                exp_avg_sqs,
                [],
                steps,
                amsgrad=False,
                lr=g["lr"],
                beta1=beta1,
                beta2=beta2,
                weight_decay=g["weight_decay"],
                eps=g["eps"],
                maximize=g["maximize"],
                grad_scale=None,
                found_inf=None,
            )
