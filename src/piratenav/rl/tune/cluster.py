"""Where a tuning run's Ray lives: a Ray of its own on this machine, or a cluster named by
``--address`` or ``RAY_ADDRESS`` (see ``docs/cluster.md``)."""

from __future__ import annotations

import os
from typing import Any

from piratenav.errors import InputError


def init_ray(address: str | None, verbose: bool) -> bool:
    """Connect to ``address`` or start Ray on this machine; True when this call started it."""
    import ray

    if ray.is_initialized():
        return False
    # Ray's own convention: RAY_ADDRESS names the cluster when no address is given
    address = address or os.environ.get("RAY_ADDRESS") or None
    os.environ.setdefault("RAY_DEDUP_LOGS", "1")
    common: dict[str, Any] = {"include_dashboard": False, "log_to_driver": verbose,
                              "logging_level": "WARNING" if not verbose else "INFO"}
    try:
        if address:
            ray.init(address=address, **common)
        else:
            # "local": a new Ray of our own, even where `ray start` left a cluster (or its
            # stale address file) on this machine; --address auto joins that one instead
            ray.init(address="local", num_cpus=os.cpu_count() or 1,
                     object_store_memory=256 * 1024**2, **common)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise InputError("--address" if address else "ray", f"could not start Ray: {err}") from None
    return True
