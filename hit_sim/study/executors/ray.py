"""Ray executor: a local Ray instance or an existing cluster (``pip install hit_sim[ray]``)."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

from hit_sim.errors import ConfigError, HitSimError
from hit_sim.study.executors.base import Executor, Task, WorkerLost

__all__ = ["RayExecutor", "check_reachable"]


# How long to wait for a cluster's address to answer before giving up on it (chosen: a cluster on a
# local network answers within milliseconds; Ray itself retries an address that does not answer
# for minutes, printing as it goes).
CONNECT_TIMEOUT = 5.0  # [s]


def check_reachable(address: str) -> None:
    """Refuse a ``host:port`` cluster address (``ray://host:port`` too) where nothing answers, before
    Ray is asked to reach it; ``auto`` and other forms are left to Ray.

    Raises:
        ConfigError: one line naming the address and what went wrong.
    """
    import socket

    if address == "auto":  # where Ray itself would look: RAY_ADDRESS, then the last cluster started here
        try:
            from ray._private.services import canonicalize_bootstrap_address  # Ray's own resolver
        except ImportError:  # (not installed: the executor says so; moved: left to Ray)
            return
        try:
            found = canonicalize_bootstrap_address(address)
        except Exception as exc:  # noqa: BLE001 - Ray raises ConnectionError, or worse, when none is found
            raise ConfigError(f"--ray-address: auto finds no running Ray cluster ({' '.join(str(exc).split())[:150]}; "
                              "expected one started with `ray start --head`, or an address)") from None
        if not found:
            return
        address = found
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT).close()
    except (OSError, ValueError, OverflowError) as exc:
        raise ConfigError(f"--ray-address: nothing answers at {address} ({getattr(exc, 'strerror', None) or exc}; "
                          "expected the address of a running Ray cluster, as `ray start --head` prints it)") from None


class RayExecutor(Executor):
    """Runs each task as a Ray task with one CPU and no retries.

    A task whose worker process or node dies (``os._exit``, a segfault) yields
    :class:`~hit_sim.study.executors.base.WorkerLost` for that trial; the others go on.

    Args:
        address: cluster address (``auto``, ``ray://head:10001``); None starts a
            local instance, unless Ray is already initialised in this process
            (then that instance is used and left running).
        max_in_flight: the most tasks submitted at once; None = all.
        num_cpus: CPUs of a local instance started here; None = all.
    """

    def __init__(self, address: str | None = None, max_in_flight: int | None = None,
                 num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ConfigError(
                "--executor ray: Ray is not installed (got executor 'ray'; expected "
                "`pip install hit_sim[ray]` first, or --executor process)"
            ) from None
        if address is not None:
            check_reachable(address)
        self._ray = ray
        self.max_in_flight = max_in_flight
        self._owns = False
        self._in_flight: dict[Any, str] = {}
        if not ray.is_initialized():
            try:
                if address is None:
                    ray.init(num_cpus=num_cpus or max_in_flight, include_dashboard=False,
                             log_to_driver=False, configure_logging=False)
                else:
                    ray.init(address=address, log_to_driver=False, configure_logging=False)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise HitSimError(f"cannot start or reach Ray at {address or 'local'}: {exc}") from None
            self._owns = True

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Task]) -> Iterator[tuple[str, Any]]:
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        queue = list(tasks)[::-1]
        limit = self.max_in_flight or len(queue) or 1
        in_flight = self._in_flight
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                key, payload = queue.pop()
                in_flight[remote.remote(payload)] = key
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                key = in_flight.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:  # its worker or node died: this trial's error row
                    msg = " ".join(str(exc).split())[:300]
                    result = WorkerLost(f"the trial's Ray task failed ({type(exc).__name__}: {msg})")
                yield key, result

    def close(self) -> None:
        for ref in list(self._in_flight):  # an interrupted sweep: stop its trials on the cluster too
            try:
                self._ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - already finished or the cluster is gone
                pass
        self._in_flight.clear()
        if self._owns:
            self._ray.shutdown()
            self._owns = False
