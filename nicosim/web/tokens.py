"""Personal links and trial orders: unguessable tokens, each annotator's own order.

A token is 128 random bits from :mod:`secrets` (22 URL-safe characters); the database keeps
only its SHA-256, so a copy of the ratings shared with a colleague grants no access. An
annotator's order is drawn from that hash: the interactions shuffled, and each attention
check put at a random place in its own stretch of the sequence (never first), so every
annotator meets the checks spread over the study, at places nobody can predict.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from collections.abc import Sequence
from typing import Final

import numpy as np

__all__ = ["TOKEN_RE", "new_token", "same_token", "token_hash", "trial_order"]

TOKEN_RE: Final = re.compile(r"[A-Za-z0-9_-]{22}")
"""What a token looks like; anything else is refused before it is looked up."""


def new_token() -> str:
    """A fresh token (128 random bits)."""
    return secrets.token_urlsafe(16)


def token_hash(token: str) -> str:
    """The hex SHA-256 of a token: what the database stores."""
    return hashlib.sha256(token.encode("ascii")).hexdigest()


def same_token(token: str, expected_hash: str) -> bool:
    """Whether ``token`` hashes to ``expected_hash`` (compared in constant time)."""
    if not TOKEN_RE.fullmatch(token):
        return False
    return hmac.compare_digest(token_hash(token), expected_hash)


def trial_order(hash_hex: str, interactions: Sequence[int], checks: Sequence[int]) -> list[int]:
    """An annotator's trials in the order they see them.

    Args:
        hash_hex: the annotator's token hash (the order's seed).
        interactions: ids of the interaction trials.
        checks: ids of the attention-check trials.

    Returns:
        Every trial id once: the interactions shuffled, check ``k`` inserted at a random place
        in the ``k``-th of ``len(checks)`` equal stretches (never at the start).
    """
    if not interactions:
        raise ValueError("a trial order needs at least one interaction")
    rng = np.random.default_rng(int(hash_hex[:32], 16))
    shuffled = iter([int(interactions[i]) for i in rng.permutation(len(interactions))])
    k, total = len(checks), len(interactions) + len(checks)
    # Stretch j of the places 1 .. total-1 is [1 + j*(total-1)//k, 1 + (j+1)*(total-1)//k):
    # never empty, since there are at least as many places as checks.
    places = {
        int(rng.integers(1 + j * (total - 1) // k, 1 + (j + 1) * (total - 1) // k)): int(c)
        for j, c in enumerate(rng.permutation(np.asarray(checks, dtype=np.int64)))
    }
    return [places[p] if p in places else next(shuffled) for p in range(total)]
