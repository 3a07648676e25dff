"""Ray for `study run --ray` and `eval --ray` (docs/design/study.md, "On a cluster (Ray)"): joining a
cluster, or starting one embedded on this machine.

Ray is an optional extra (`pip install morphformer[ray]`), imported only here and in the modules that
run work on it (study/ray_backend.py, evaluate/ray_eval.py), so the base install never needs it.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import ModuleType

from morphformer.errors import ConfigError


def add_ray_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """`--ray [ADDRESS]`: None when absent, "" (embedded) without an address."""
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help=f"run {what} on Ray: embedded on this machine, or on the cluster at ADDRESS ('auto': this node's); "
        "pip install morphformer[ray]",
    )


def require_ray() -> ModuleType:
    try:
        import ray
    except ImportError as err:
        raise ConfigError("--ray needs Ray, an optional extra: pip install morphformer[ray]") from err
    return ray


QUIET = {"logging_level": logging.WARNING, "log_to_driver": False}  # workers' logs stay in Ray's session folder
STARTS = 3  # tries to start an embedded Ray: its node must come up within 30 s, which a loaded machine can miss


def start_embedded(num_cpus: int | None = None):
    """Ray on this machine with `num_cpus` CPUs (default all), without a dashboard; its context."""
    ray = require_ray()
    for attempt in range(STARTS):
        try:
            return ray.init(num_cpus=num_cpus, include_dashboard=False, **QUIET)
        except Exception as err:  # Ray's start-up timeout is a bare Exception
            ray.shutdown()
            if "timed out during startup" not in str(err) or attempt == STARTS - 1:
                raise


def _join(ray: ModuleType, address: str):
    try:
        return ray.init(address=address, **QUIET)
    except (ConnectionError, RuntimeError, ValueError) as err:
        raise ConfigError(
            f"--ray {address}: cannot join a Ray cluster there ({err}); start one with `ray start --head`, "
            "or leave the address out to run Ray on this machine"
        ) from err


@contextmanager
def ray_session(address: str | None, log: Callable[[str], None] = print) -> Iterator[None]:
    """Ray for the block. With `address` (`ray start --head`'s address, or "auto" for the cluster this
    node is part of) it joins that cluster; without, it starts Ray embedded on this machine with all its
    cores, quietly and without a dashboard, and stops it afterwards. A Ray already initialised in this
    process (a test's, a notebook's) is used as it is and left running. The dashboard's address is
    logged when there is one."""
    ray = require_ray()
    if ray.is_initialized():
        yield
        return
    context = _join(ray, address) if address else start_embedded()
    try:
        if context.dashboard_url:
            log(f"Ray dashboard: http://{context.dashboard_url}")
        yield
    finally:
        ray.shutdown()
