"""Process-wide settings a computation needs, set for its duration and restored afterwards.

torch keeps its thread count, its global generator and its deterministic-kernels switch per
process. A library function that needs one thread (a replay worker beside others, on one core
each) or a seeded, deterministic training sets them here, in a ``with`` block, so that its
caller finds them as they were: ``run_replay(workers=1)`` leaves ``torch.get_num_threads()``
unchanged. The same shape as :func:`affect.media.decoder_threads`.

:func:`user_cache` is the one reader of ``XDG_CACHE_HOME`` (docs/environment.md lists every
variable the project reads).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["seeded_torch", "torch_threads", "user_cache"]


def user_cache() -> Path:
    """The user's cache folder of nicosim: ``$XDG_CACHE_HOME/nicosim``, else
    ``~/.cache/nicosim`` (the models cache's default and the FER2013 weights' are in it)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "nicosim"


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block on ``n`` torch threads (intra-op), then restore the caller's count.

    Raises:
        ValueError: ``n`` < 1.
    """
    import torch

    if n < 1:
        raise ValueError(f"torch threads must be >= 1, got {n}")
    before = torch.get_num_threads()
    if before != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)


@contextlib.contextmanager
def seeded_torch(seed: int, deterministic: bool = True) -> Iterator[None]:
    """Run the block with torch's global generator seeded by ``seed`` (and, by default, only
    deterministic kernels), then restore the caller's generator state and kernel switch.

    For code that draws from torch's global generator (``nn.Module`` initialisation, dropout);
    code that can take a :class:`torch.Generator` of its own should (DDPG does).
    """
    import torch

    was_deterministic = torch.are_deterministic_algorithms_enabled()
    was_warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        if deterministic:
            torch.use_deterministic_algorithms(True)
        try:
            yield
        finally:
            torch.use_deterministic_algorithms(was_deterministic, warn_only=was_warn_only)
