"""Ray as an optional backend: a :class:`RayExecutor` with the ``submit`` / ``map`` interface of
:class:`concurrent.futures.ProcessPoolExecutor`, so that code written for worker processes sends the same
tasks, cut the same way, to a Ray cluster instead (``pip install 'afsmc-gym[distributed]'``).

A local Ray instance is started when no ``address`` is given (``ray.init(num_cpus=...)``) and stopped on exit;
with an ``address`` (``"auto"``, ``"ray://head:10001"`` or ``"head:6379"``) the executor connects to a running
cluster (see ``docs/distributed.md``) and leaves it running. Each task takes one CPU.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future
from pathlib import Path
from types import TracebackType
from typing import Any

__all__ = ["CONNECT_TIMEOUT", "RayExecutor", "check_address", "check_cpus", "ray_available", "require_ray"]

#: Seconds to wait for a Ray head at ``--address`` to answer before giving up (Ray itself would retry for good).
CONNECT_TIMEOUT = 10.0

INSTALL_HINT = "pip install 'afsmc-gym[distributed]' (or: pip install -c constraints.txt 'ray[default]==2.60.*')"


def ray_available() -> bool:
    """Whether Ray can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def require_ray() -> Any:
    """The ``ray`` module, or ``ImportError`` with the install hint."""
    try:
        import ray
    except ImportError:
        raise ImportError(f"the Ray backend needs ray, which is not installed: {INSTALL_HINT}") from None
    return ray


def check_cpus(num_cpus: Any, option: str = "--cpus") -> int | None:
    """``num_cpus`` if it is None or a whole number >= 1; ``ValueError`` naming it otherwise (every task takes one
    CPU: an instance of 0 CPUs would run none of them and wait for good)."""
    if num_cpus is None:
        return None
    if isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1:
        raise ValueError(f"{option} must be a whole number >= 1 (each task takes one CPU), got {num_cpus!r}")
    return num_cpus


def check_address(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Check that a Ray head answers at ``address`` (``"host:port"`` or ``"ray://host:port"``; ``"auto"`` is
    left to Ray) within ``timeout`` seconds: ``ConnectionError`` naming the address otherwise, instead of Ray's
    endless retries. A malformed address raises ``ValueError``."""
    if address == "auto":
        return
    hostport = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--address must be 'auto', 'host:port' or 'ray://host:port', got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ConnectionError(
            f"no Ray head answers at --address {address!r} within {timeout:g} s ({exc}); start one with "
            "`ray start --head` there, or leave out --address for a local instance"
        ) from None


def _call(fn: Callable[..., Any], *args: Any) -> Any:
    return fn(*args)


class RayExecutor:
    """``submit(fn, *args)`` and ``map(fn, items)`` as Ray tasks of one CPU each.

    ``num_cpus``: the CPUs of the local instance (default: all; at least 1); ignored with an ``address``, whose
    head must answer within ``connect_timeout`` seconds (:func:`check_address`). On a local
    instance the workers import this very ``afsmc_gym`` (its folder is put on their ``PYTHONPATH``); on a
    cluster, every node must have afsmc-gym installed (the same version).
    """

    def __init__(
        self, address: str | None = None, num_cpus: int | None = None, connect_timeout: float = CONNECT_TIMEOUT
    ) -> None:
        check_cpus(num_cpus)
        if address:
            check_address(address, connect_timeout)
        ray = require_ray()
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                root = str(Path(__file__).resolve().parents[1])  # the folder that holds afsmc_gym
                path = os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])
                ray.init(
                    num_cpus=num_cpus,
                    include_dashboard=False,
                    log_to_driver=False,
                    runtime_env={"env_vars": {"PYTHONPATH": path}},
                )
            self._started = True
        self._remote = ray.remote(num_cpus=1)(_call)

    @property
    def cpus(self) -> int:
        """The CPUs the cluster has."""
        return int(self._ray.cluster_resources().get("CPU", 1))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        """Run ``fn(*args)`` as a Ray task; a :class:`concurrent.futures.Future` of its result."""
        future: Future[Any] = self._remote.remote(fn, *args).future()
        return future

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        """``fn(item)`` for every item as Ray tasks, all submitted at once; the results in order."""
        refs = [self._remote.remote(fn, item) for item in items]
        return iter(self._ray.get(refs))

    def shutdown(self) -> None:
        """Stop the local instance this executor started (a cluster it connected to keeps running)."""
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()
        self._started = False

    def __enter__(self) -> RayExecutor:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.shutdown()
