"""Episodes as Ray tasks: the ``workers=K`` of :func:`agents.evaluation.evaluate`,
:func:`agents.evaluation.compare`, :func:`agents.demonstrations.collect_demonstrations` and
:func:`agents.aggregation.dagger`.

The seeded episodes ``seed + i`` (``i < n``) are cut into contiguous chunks; each chunk is one Ray
task that runs the *serial* function on its episodes (``seed = seed + start``) in a worker
process, and the chunks' results are put back together in episode order. Every episode depends
only on its own seed (``env.reset(seed=seed + i)``, the planner reset at its start, and in
:func:`~agents.demonstrations.collect_demonstrations` a noise/mixing generator seeded per episode), so
the rows are those of the serial run, in the same order; only the wall-clock columns
(``plan_ms``, ``meta["wall_s"]``) differ.

Policies cross to the workers as *specs*: ``"expert"``, ``"classic"``, a path, or a factory
``env -> policy`` (a class or a module-level function), so a planner expert is rebuilt in each
worker from its env and never pickled. A planner-policy *instance* is refused. Learnt models (an
SB3 model, a DAgger clone driving) are plain networks and are shipped to the workers.

Ray is imported only here, on use (the ``distributed`` extra). :func:`init_ray` starts a local
instance unless ``address`` (or ``RAY_ADDRESS``) names a cluster to join.
"""

from __future__ import annotations

import math
import os
import socket
from collections.abc import Callable
from typing import Any

import numpy as np

#: what to install for the Ray code paths
PIP_HINT = "pip install 'bjadwa[distributed]'"
#: object store of a local Ray instance (bytes): episode results are small
LOCAL_OBJECT_STORE_BYTES = 256 * 1024 ** 2
#: tries to start a local Ray instance (its raylet may miss Ray's start-up deadline on a busy machine)
LOCAL_START_ATTEMPTS = 2
#: seconds to wait for a cluster address to answer before giving up
CONNECT_TIMEOUT_S = 10.0
#: guided scheduling: each chunk is the remaining episodes over ``CHUNK_DIVISOR × workers``, so
#: chunks shrink towards the end and the workers finish together, while the first, large chunks
#: keep each task's env and policy construction small beside its episodes
CHUNK_DIVISOR = 2


class MissingExtra(ImportError, ValueError):
    """The ``distributed`` extra is not installed (a ``ValueError`` too, so the CLI prints it)."""


class ClusterUnreachable(ConnectionError, ValueError):
    """A Ray address that does not answer (a ``ValueError`` too, so the CLI prints it)."""


def import_ray(rllib: bool = False) -> Any:
    """``import ray`` (and with ``rllib``, ``ray.rllib``), or :class:`MissingExtra` naming the pip
    command."""
    try:
        import ray

        if rllib:
            import ray.rllib  # noqa: F401
    except ImportError as exc:
        raise MissingExtra(f"Ray is not installed; install the distributed extra: {PIP_HINT}") from exc
    return ray


def check_workers(workers: Any) -> int | None:
    """``workers`` as an int >= 1 (None: serial), else ``ValueError``."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be a positive integer (or None for serial), got {workers!r}")
    return int(workers)


def _check_reachable(address: str) -> None:
    """A TCP connection to ``host:port`` within :data:`CONNECT_TIMEOUT_S`, else ``ConnectionError``
    naming the address (``ray.init`` itself retries an unreachable cluster for minutes)."""
    target = address.split("://", 1)[-1]
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"Ray address {address!r} is not host:port (e.g. 10.0.0.1:6379), 'auto' or "
                         "ray://host:port")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ClusterUnreachable(f"cannot reach the Ray cluster at {address!r} ({exc}); start it with "
                              f"`ray start --head --port={port}` on that machine, or omit --address "
                              "for a local Ray instance") from exc


def init_ray(address: str | None = None, num_cpus: int | None = None) -> Any:
    """Connect to Ray once per process and return the ``ray`` module.

    With neither ``address`` nor ``RAY_ADDRESS``: a local instance on this machine (``num_cpus``,
    default all cores, a small object store, no dashboard). With an address (``host:port`` of a
    head started by ``ray start --head``, ``ray://host:port`` or ``"auto"``): join that cluster;
    an address that does not answer raises :class:`ClusterUnreachable` naming it. Ray already running in
    this process (e.g. the caller's own ``ray.init``) is used as it is.
    """
    ray = import_ray()
    if ray.is_initialized():
        return ray
    address = address or os.environ.get("RAY_ADDRESS") or None
    quiet = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR"}
    if address is None:
        for attempt in range(LOCAL_START_ATTEMPTS):
            try:
                ray.init(num_cpus=num_cpus, object_store_memory=LOCAL_OBJECT_STORE_BYTES, **quiet)
                break
            except Exception as exc:  # Ray gives its raylet a fixed 30 s to register
                ray.shutdown()
                if "timed out during startup" not in str(exc) or attempt + 1 == LOCAL_START_ATTEMPTS:
                    raise
    else:
        if address != "auto":
            _check_reachable(address)
        ray.init(address=address, **({} if address.startswith("ray://") else quiet))
    return ray


def chunks(n: int, workers: int) -> list[tuple[int, int]]:
    """``(start, count)`` of contiguous episode chunks covering ``range(n)`` for ``workers``, in
    order and shrinking (guided self-scheduling: ``ceil(remaining / (CHUNK_DIVISOR · workers))``),
    so that the last tasks handed to the free workers are single episodes."""
    out: list[tuple[int, int]] = []
    start = 0
    while start < n:
        count = math.ceil((n - start) / (CHUNK_DIVISOR * max(1, workers)))
        out.append((start, count))
        start += count
    return out


def map_chunks(fn: Callable[..., Any], n: int, workers: int, *args: Any, **kwargs: Any) -> list[Any]:
    """``fn(start, count, *args, **kwargs)`` for every chunk of :func:`chunks`, as Ray tasks with at
    most ``workers`` running at once; the results in chunk order."""
    ray = init_ray()
    remote = ray.remote(num_cpus=1, max_retries=0)(fn)
    shared = [ray.put(a) for a in args]
    todo = chunks(n, workers)
    pending: dict[Any, int] = {}
    results: list[Any] = [None] * len(todo)
    next_chunk = 0
    while next_chunk < len(todo) or pending:
        while next_chunk < len(todo) and len(pending) < workers:
            start, count = todo[next_chunk]
            pending[remote.remote(start, count, *shared, **kwargs)] = next_chunk
            next_chunk += 1
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            results[pending.pop(ref)] = ray.get(ref)
    return results


def check_spec(spec: Any, what: str = "policy") -> None:
    """Refuse a planner-policy instance (it is rebuilt in each worker from a spec instead)."""
    from agents.expert import PlannerPolicy

    if isinstance(spec, PlannerPolicy):
        raise ValueError(f"with workers, give the {what} as a spec each worker rebuilds ('expert', "
                         f"'classic' or a factory env -> policy such as {type(spec).__name__}), not a "
                         f"{type(spec).__name__} instance")


# ------------------------------------------------------------------------------- evaluation
def _evaluate_chunk(start: int, count: int, spec: Any, env_id: str, seed: int,
                    config: dict[str, Any] | None, keep_traces: int) -> tuple[list, list]:
    from agents.evaluation import evaluate

    report = evaluate(spec, env_id, count, seed + start, config, keep_traces=max(0, keep_traces - start),
                      progress=False)
    return report.rows, report.traces


def evaluate_rows(spec: Any, env_id: str, n_episodes: int, seed: int, config: dict[str, Any] | None,
                  keep_traces: int, workers: int) -> tuple[list[dict[str, Any]], list[Any]]:
    """The rows and traces of :func:`agents.evaluation.evaluate`, the episodes run as Ray tasks."""
    check_spec(spec)
    parts = map_chunks(_evaluate_chunk, n_episodes, workers, spec, env_id, seed, config, keep_traces)
    return [r for rows, _ in parts for r in rows], [t for _, traces in parts for t in traces]


# ---------------------------------------------------------------------------- demonstrations
def _collect_chunk(start: int, count: int, env_id: str, seed: int, kwargs: dict[str, Any]) -> Any:
    from agents.demonstrations import collect_demonstrations

    return collect_demonstrations(env_id, count, seed=seed + start, progress=False, **kwargs)


def collect_parts(env_id: str, n_episodes: int, seed: int, workers: int, kwargs: dict[str, Any]) -> list:
    """:func:`agents.demonstrations.collect_demonstrations` of contiguous episode chunks as Ray tasks;
    the parts in episode order (to concatenate)."""
    check_spec(kwargs.get("policy"), "expert")
    return map_chunks(_collect_chunk, n_episodes, workers, env_id, seed, kwargs)


def _success_chunk(start: int, count: int, model: Any, env_id: str, seed: int,
                   config: dict[str, Any] | None, frames: int) -> list[bool]:
    from agents.envs import make_env
    from agents.evaluation import run_episode
    from agents.policies import env_policy

    env = make_env(env_id, config, frames)
    policy = env_policy(model, env)
    try:
        return [bool(run_episode(env, policy, seed + start + i)[0]["success"]) for i in range(count)]
    finally:
        env.close()


def clone_successes(model: Any, env_id: str, n_episodes: int, seed: int, config: dict[str, Any] | None,
                    frames: int, workers: int) -> list[bool]:
    """Per-episode closed-loop successes of ``model`` driving alone (as
    :func:`agents.bc.clone_success`), the episodes run as Ray tasks."""
    parts = map_chunks(_success_chunk, n_episodes, workers, model, env_id, seed, config, frames)
    return [s for part in parts for s in part]
