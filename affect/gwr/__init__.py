"""Growing-When-Required network (Marsland, Shapiro and Nehmzow, 2002), trained compiled.

One training step, for an input ``x`` with optional label ``l`` (this is the whole algorithm; the
plainly written reference in ``tests/affect/gwr/test_gwr_reference.py`` follows it line by line):

1. Find the best and second-best matching nodes ``b`` and ``s`` (Euclidean distance) and the
   activity ``a = exp(-||x - w_b||)``.
2. If ``a < activity_threshold``, ``h_b < firing_threshold`` and the network has fewer than
   ``max_nodes`` nodes: insert ``r`` with ``w_r = (w_b + x) / 2``, ``h_r = 1`` and a label
   histogram holding ``label_increment`` at ``l``; connect ``r`` to ``b`` and to ``s`` (age 0) and
   remove the edge ``b-s``.
3. Otherwise: connect ``b-s`` (age 0, created if missing); move ``b`` and each neighbour ``n`` of
   ``b`` toward ``x``: ``w += eps * h * (x - w)`` (``epsilon_b`` for ``b``, ``epsilon_n`` for
   neighbours); habituate their firing counters, ``h += tau * (kappa * (1 - h) - 1)`` (``tau_b``,
   ``tau_n``); add ``label_increment`` to ``b``'s histogram at ``l`` and take
   ``label_decrement`` from its other bins, floored at 0.
4. Age the edges: with ``edge_aging='winner'`` (Marsland et al.) every edge of ``b`` by one,
   then remove edges older than ``max_age`` and the nodes they leave without edges (highest
   index first; the last node moves into a removed node's slot). With ``edge_aging='all'``
   (Parisi's gwr-tb) every edge by one, and that removal waits for the end of each epoch. With
   ``edge_aging='interaction'`` nothing ages during a :meth:`GWR.partial_fit` call (one
   interaction, all its epochs); when it ends every edge ages by one, a node that won in none
   of the last ``max_age`` calls loses its edges, and the removal follows.

The label histograms never steer training; they only name the nodes (:meth:`GWR.node_labels`).

The package's modules: the network itself in :mod:`affect.gwr.network`, its configuration in
:mod:`affect.gwr.config`, input scaling in :mod:`affect.gwr.inputs`, the storage that makes a
step cheap in :mod:`affect.gwr.graph`, the compiled training loop in :mod:`affect.gwr.kernels`
and the save format in :mod:`affect.gwr.io`.
"""

from __future__ import annotations

from affect.gwr.config import GWRConfig
from affect.gwr.io import FORMAT, VERSION
from affect.gwr.network import GWR

__all__ = ["FORMAT", "GWR", "VERSION", "GWRConfig"]
