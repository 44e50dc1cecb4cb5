"""Imitation learning, re-exported from where it lives (kept for ``from agents.imitation import ...``):

* :mod:`agents.demonstrations` — the :class:`Demonstrations` data set and
  :func:`collect_demonstrations`;
* :mod:`agents.bc` — :func:`behaviour_clone` with its :class:`BCOptions`, and
  :func:`clone_success`;
* :mod:`agents.aggregation` — :func:`dagger` with its :class:`DAggerOptions`, and
  :func:`failure_weights`.
"""

from __future__ import annotations

from agents.aggregation import DAggerOptions, dagger, failure_weights
from agents.bc import BC_LOSSES, BCOptions, behaviour_clone, clone_success
from agents.demonstrations import (
    Demonstrations,
    Observations,
    checked_env_id,
    collect_demonstrations,
    obs_concat,
    obs_len,
    obs_shapes,
    obs_stack,
    obs_take,
    space_shapes,
)

__all__ = ["BC_LOSSES", "BCOptions", "DAggerOptions", "Demonstrations", "Observations", "behaviour_clone",
           "checked_env_id", "clone_success", "collect_demonstrations", "dagger", "failure_weights",
           "obs_concat", "obs_len", "obs_shapes", "obs_stack", "obs_take", "space_shapes"]
