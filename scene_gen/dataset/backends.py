"""Where scenes are made: this process, a local process pool, or a Ray cluster (extra `distributed`).

Each backend runs `run_job` once per scene and yields its JobOutcome as scenes finish. Workers write
the scene's files themselves (into the shared output folder), so only small outcomes travel back.
Every scene's bytes depend only on its job, so the dataset is the same for any backend and worker count.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator

from toolkit.errors import ConfigError
from toolkit.extras import require

#: Ray retries a scene whose worker died (crash, OOM kill) this many times; application errors are not retried.
RAY_TASK_RETRIES = 3
#: What counts as a Ray address: auto, local, ray://..., host:port (an IPv6 host in brackets).
RAY_ADDRESS = re.compile(r"^(auto|local|ray://\S+|[A-Za-z0-9][A-Za-z0-9.\-]*:\d{1,5}|\[[0-9A-Fa-f:.]+\]:\d{1,5})$")


def looks_like_ray_address(value: str) -> bool:
    """Whether `value` is a Ray address (`auto`, `host:port`, `ray://host:port`) rather than, say, KEY=VALUE."""
    return bool(RAY_ADDRESS.match(value))


def local_outcomes(run_job: Callable, todo: list, args: tuple, workers: int) -> Iterator:
    if workers <= 1 or len(todo) <= 1:
        for job in todo:
            yield run_job(job, *args)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn, not fork: Open3D's and Embree's thread pools do not survive a fork
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        futures = [pool.submit(run_job, job, *args) for job in todo]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for f in futures:
                f.cancel()


def ray_outcomes(run_job: Callable, todo: list, args: tuple, workers: int, address: str | None) -> Iterator:
    """One Ray task per scene (1 CPU each). `address` None starts a local cluster of `workers` CPUs;
    "auto" or "ray://host:port" joins a running one (whose workers must see the output folder and have
    this package installed)."""
    ray = require("ray", "--ray (Ray-cluster generation)")
    started = False
    if not ray.is_initialized():
        import logging

        # WARNING: Ray's INFO line ("Started a local Ray instance.") is chatter that --quiet must not print
        if address is None:
            ray.init(num_cpus=max(workers, 1), include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        else:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=RAY_TASK_RETRIES)(run_job)
        pending = [task.remote(job, *args) for job in todo]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                yield ray.get(done[0])
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
    finally:
        if started:
            ray.shutdown()


def outcomes(run_job: Callable, todo: list, args: tuple, workers: int, ray_address: str | None | bool) -> Iterator:
    """ray_address False: local; True: a local Ray cluster; a string: that cluster."""
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if ray_address is False:
        return local_outcomes(run_job, todo, args, workers)
    if isinstance(ray_address, str) and not looks_like_ray_address(ray_address):
        raise ConfigError(f"{ray_address!r} is not a Ray address (auto, host:port or ray://host:port)")
    return ray_outcomes(run_job, todo, args, workers, None if ray_address is True else str(ray_address))
