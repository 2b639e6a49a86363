"""dm_control tasks of the NICO head, registered as in :mod:`dm_control.suite`.

```python
from nicosim import tasks
env = tasks.load("nico_head", "express", task_kwargs={"random": 0})
```

Each domain is a module with a ``SUITE`` of task factories; :data:`ALL_TASKS` lists every
(domain, task) pair, and :func:`load` builds one as a ``dm_control.rl.control.Environment``.
"""

from __future__ import annotations

from typing import Any

from dm_control.rl import control

from nicosim.errors import InvalidInput
from nicosim.tasks import nico_head

__all__ = ["ALL_TASKS", "BENCHMARKING", "DOMAINS", "TASKS_BY_DOMAIN", "load"]

DOMAINS: dict[str, Any] = {"nico_head": nico_head}
"""Domain name -> module with a ``SUITE``."""

ALL_TASKS: tuple[tuple[str, str], ...] = tuple(
    (domain, task) for domain in sorted(DOMAINS) for task in DOMAINS[domain].SUITE
)
BENCHMARKING: tuple[tuple[str, str], ...] = tuple(
    (domain, task)
    for domain in sorted(DOMAINS)
    for task in DOMAINS[domain].SUITE.tagged("benchmarking")
)
TASKS_BY_DOMAIN: dict[str, tuple[str, ...]] = {d: tuple(DOMAINS[d].SUITE) for d in DOMAINS}


def load(
    domain_name: str,
    task_name: str,
    task_kwargs: dict[str, Any] | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    visualize_reward: bool = False,
) -> control.Environment:
    """Build a registered task as a dm_control environment.

    Args:
        domain_name: e.g. ``"nico_head"``.
        task_name: e.g. ``"express"``.
        task_kwargs: keyword arguments of the task factory; ``{"random": seed}`` seeds it.
        environment_kwargs: keyword arguments of ``control.Environment``.
        visualize_reward: accepted for dm_control compatibility; the NICO scene has no reward
            colours, so True is refused.

    Raises:
        InvalidInput: (a ValueError) unknown domain or task (the message lists the valid
            ones), or ``visualize_reward=True``.
    """
    if domain_name not in DOMAINS:
        raise InvalidInput(f"unknown domain {domain_name!r}; domains: {', '.join(sorted(DOMAINS))}")
    suite = DOMAINS[domain_name].SUITE
    if task_name not in suite:
        raise InvalidInput(
            f"unknown task {task_name!r} in domain {domain_name!r}; tasks: {', '.join(suite)}"
        )
    if visualize_reward:
        raise InvalidInput("the nico_head tasks do not visualise rewards (no reward colours)")
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    return suite[task_name](**kwargs)
