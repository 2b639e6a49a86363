"""Training of nicosim's learners as library functions with typed, frozen configurations.

* :mod:`nicosim.training.perception`: the MCCNN on synthetic actors, RAVDESS or SAVEE
  (:class:`~nicosim.training.perception.PerceptionTraining`,
  :func:`~nicosim.training.perception.train_perception`);
* :mod:`nicosim.training.expression`: the DDPG expression actor's pre-training on the
  ``nico_head/express`` task (:class:`~nicosim.training.expression.ExpressionTraining`,
  :func:`~nicosim.training.expression.train_expression`, the loop
  :func:`~nicosim.training.expression.pretrain`), with its reward curve and face gallery
  (:mod:`nicosim.training.expression_outputs`).

``nicosim train perception|expression`` are thin adapters over these; the story replay's
model cache (:mod:`nicosim.cache.models`) calls them directly.
"""

from typing import Final

__all__ = ["SEED_MOST"]

SEED_MOST: Final = 2**32 - 1
"""The largest seed a training takes (as the replay's ``--seed``): numpy's legacy seeding,
which the dm_control task uses, takes 32 bits."""
