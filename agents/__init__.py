"""bjadwa agents: policies on top of the env — the planner expert, evaluation, RL training and
behaviour cloning."""

from __future__ import annotations

import importlib

#: public name -> module defining it, imported on first use so that ``import agents`` (and
#: ``bjadwa demo``) needs neither torch nor stable-baselines3 (the ``rl`` extra).
_LAZY_EXPORTS: dict[str, str] = {
    "ExpertPolicy": "agents.expert",
    "ClassicPolicy": "agents.expert",
    "evaluate": "agents.evaluation",
    "compare": "agents.evaluation",
    "EvaluationReport": "agents.evaluation",
    "Comparison": "agents.evaluation",
    "benchmark": "agents.protocol",
    "BenchmarkResult": "agents.protocol",
    "train": "agents.training",
    "load_policy": "agents.training",
    "plot_learning_curves": "agents.training",
    "collect_demonstrations": "agents.demonstrations",
    "Demonstrations": "agents.demonstrations",
    "behaviour_clone": "agents.bc",
    "BCOptions": "agents.bc",
    "dagger": "agents.aggregation",
    "DAggerOptions": "agents.aggregation",
    "train_rllib": "agents.rllib",
    "load_rllib_policy": "agents.rllib",
}


def __getattr__(name: str):
    module = _LAZY_EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'agents' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY_EXPORTS))


__all__ = sorted(_LAZY_EXPORTS)
