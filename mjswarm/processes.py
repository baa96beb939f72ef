"""Work outside this process: children that must not outlive their parent (mjswarm-ablate's pool workers,
environment workers) and the Ray cluster that cells and rollout workers run on with ``--ray``."""

from __future__ import annotations

import os
import sys
from typing import Any


def die_with_parent() -> None:
    """Run first in a child process: it gets SIGKILL when its parent dies (Linux), so a killed driver leaves
    no orphan training, writing or stepping on."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent died before the call: follow it now
            os._exit(1)


def connect_ray(address: str, num_cpus: int, flag: str = "--ray") -> tuple[Any, bool]:
    """(the ray module, whether this call started it): joins the cluster at ``address`` ('auto',
    'ray://host:10001', 'host:6379') or, for 'local', starts a private instance of ``num_cpus`` CPUs.
    Raises RuntimeError naming ``flag`` when Ray is missing or the cluster cannot be reached."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError(f"{flag} needs Ray: pip install 'mjswarm[ray]'") from exc
    if ray.is_initialized():
        return ray, False
    if address == "local":
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        return ray, True
    try:
        ray.init(address=address, log_to_driver=False)
    except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ValueError, ...
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RuntimeError(f"{flag} {address}: cannot connect to a Ray cluster: {first}") from None
    return ray, True
