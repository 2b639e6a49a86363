"""The search spaces of ``nicosim tune``: what is searched, over which range, from which default.

``expression`` (the DDPG of :class:`~affect.expression.ddpg_config.DDPGConfig`; the paper's
architecture keeps its shape, three equal dense layers in the actor, a mood and an action
branch and one joint layer in the critic, and only the widths are searched):

============================  =========================  ==============  =====================
parameter                     range                      scale           default (the project)
============================  =========================  ==============  =====================
``actor_lr``                  1e-5 .. 1e-2               log             2.5e-4
``critic_lr``                 1e-4 .. 1e-2               log             1.5e-3
``tau``                       0.005 .. 0.2               log             0.05
``noise``                     gaussian, ou               choice          gaussian
``noise_sigma``               0.05 .. 0.6                linear          0.3
``noise_final_ratio``         0.1 .. 1.0                 linear          2/3 (0.2 / 0.3)
``updates_per_episode``       1 .. 16                    integer         8
``batch_size``                32, 64, 128, 256           choice          128
``branch_units``              20 .. 100, step 10         integer         50 (paper)
``critic_units``              20 .. 100, step 10         integer         50 (paper)
``critic_joint_units``        5 .. 30, step 5            integer         10 (paper)
============================  =========================  ==============  =====================

``noise_sigma_final`` is ``noise_sigma * noise_final_ratio``; the noise decays over the first
80 % of a trial's episodes (as 800 of the paper's 1000).

``perception`` (the MCCNN's :class:`~affect.perception.training.TrainConfig` and the widths of
:class:`~affect.perception.mccnn.MCCNNConfig`; the 300-d fused layer the memories read, the
convolutions and the stages are the paper's and stay; the vision channel and the audio swap
are the tuning's settings, ``--vision`` and ``--audio-swap``, the project's by default):

============================  =========================  ==============  =====================
parameter                     range                      scale           default (the project)
============================  =========================  ==============  =====================
``lr_vision``                 1e-4 .. 1e-2               log             2e-3
``lr_audio``                  1e-4 .. 1e-2               log             1e-3
``lr_joint``                  5e-5 .. 5e-3               log             5e-4
``weight_decay``              1e-6 .. 1e-2               log             1e-4
``batch_size``                16, 32, 64                 choice          32
``dropout``                   0.2 .. 0.6                 linear          0.5
``channel_dense``             200 .. 600, step 100       integer         400
============================  =========================  ==============  =====================

A new tuning study runs the defaults as its first trial, so the report says what the search
gained over them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final, Literal

__all__ = ["SPACES", "Param", "Space", "defaults", "suggest"]


@dataclass(frozen=True)
class Param:
    """One searched hyper-parameter."""

    name: str
    kind: Literal["float", "int", "choice"]
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    step: int = 1
    choices: tuple[Any, ...] = ()
    default: Any = None

    def suggest(self, trial: Any) -> Any:
        """Draw (or replay, for an enqueued trial) this parameter's value from ``trial``."""
        if self.kind == "float":
            return trial.suggest_float(self.name, self.low, self.high, log=self.log)
        if self.kind == "int":
            return trial.suggest_int(self.name, int(self.low), int(self.high), step=self.step)
        return trial.suggest_categorical(self.name, list(self.choices))

    def contains(self, value: Any) -> bool:
        """Whether ``value`` lies in this parameter's range."""
        if self.kind == "choice":
            return value in self.choices
        ok = self.low <= value <= self.high
        return ok and (self.kind == "float" or (value - self.low) % self.step == 0)


Space = tuple[Param, ...]

SPACES: Final[dict[str, Space]] = {
    "expression": (
        Param("actor_lr", "float", 1e-5, 1e-2, log=True, default=2.5e-4),
        Param("critic_lr", "float", 1e-4, 1e-2, log=True, default=1.5e-3),
        Param("tau", "float", 0.005, 0.2, log=True, default=0.05),
        Param("noise", "choice", choices=("gaussian", "ou"), default="gaussian"),
        Param("noise_sigma", "float", 0.05, 0.6, default=0.3),
        Param("noise_final_ratio", "float", 0.1, 1.0, default=0.2 / 0.3),
        Param("updates_per_episode", "int", 1, 16, default=8),
        Param("batch_size", "choice", choices=(32, 64, 128, 256), default=128),
        Param("branch_units", "int", 20, 100, step=10, default=50),
        Param("critic_units", "int", 20, 100, step=10, default=50),
        Param("critic_joint_units", "int", 5, 30, step=5, default=10),
    ),
    "perception": (
        Param("lr_vision", "float", 1e-4, 1e-2, log=True, default=2e-3),
        Param("lr_audio", "float", 1e-4, 1e-2, log=True, default=1e-3),
        Param("lr_joint", "float", 5e-5, 5e-3, log=True, default=5e-4),
        Param("weight_decay", "float", 1e-6, 1e-2, log=True, default=1e-4),
        Param("batch_size", "choice", choices=(16, 32, 64), default=32),
        Param("dropout", "float", 0.2, 0.6, default=0.5),
        Param("channel_dense", "int", 200, 600, step=100, default=400),
    ),
}
"""The searched parameters of each tunable (see the module docstring)."""


def suggest(trial: Any, space: Space) -> dict[str, Any]:
    """One configuration of ``space`` from an Optuna trial (its sampler decides)."""
    return {p.name: p.suggest(trial) for p in space}


def defaults(space: Space) -> dict[str, Any]:
    """The project's own configuration, as a point of ``space``."""
    return {p.name: p.default for p in space}
