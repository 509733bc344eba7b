"""Compile the numba kernels into numba's on-disk cache before a user needs them.

Without a warm cache the first ``ekf`` run of a fresh install spends 30-80 s compiling (on 2
cores; measured per kernel in docs/performance.md). :func:`warm_kernel_cache` runs the
estimators that use numba (``ekf``, ``ekf-rts``) on a short simulated flight, which compiles
every kernel with the argument types real runs use, and reports where the cache is.

Where numba keeps the cache (numba's own rule): ``$NUMBA_CACHE_DIR`` when set; else the
``__pycache__`` folders beside slamnav's source files when they are writable (a checkout, or a
virtual environment's site-packages); else the user-wide ``~/.cache/numba``. A cache written by
one user for one install is found by later runs of the same install.
"""

from __future__ import annotations

import importlib
import logging
import time
from dataclasses import dataclass

from .errors import SlamnavError
from .progress import NULL_PROGRESS, Progress

log = logging.getLogger(__name__)

#: the modules that define numba kernels
KERNEL_MODULES = ("slamnav.ins._kernels", "slamnav.ins.error_model", "slamnav.ekf._propagate",
                  "slamnav.ekf._update")
WARMUP_SCENARIO = "paper_uav"
WARMUP_DURATION_S = 30.0
WARMUP_ESTIMATORS = ("ekf", "ekf-rts")
#: the kernels the estimators call from Python (the others are compiled into them)
ENTRY_KERNELS = (("slamnav.ekf._propagate", "propagate"), ("slamnav.ekf._update", "gnss_update"))


@dataclass(frozen=True)
class WarmupReport:
    seconds: float
    entry_kernels: tuple[str, ...]  #: each with its compiled (or cache-loaded) signature
    cache_dirs: tuple[str, ...]


def kernel_dispatchers() -> list:
    """Every numba dispatcher defined in :data:`KERNEL_MODULES`."""
    from numba.core.registry import CPUDispatcher
    out = []
    for name in KERNEL_MODULES:
        mod = importlib.import_module(name)
        out += [v for v in vars(mod).values()
                if isinstance(v, CPUDispatcher) and v.py_func.__module__ == name]
    return out


def warm_kernel_cache(progress: Progress = NULL_PROGRESS) -> WarmupReport:
    """Run the numba estimators on a short simulated flight (compiling or loading every kernel)."""
    from .config import default_config
    from .estimator import get_estimator
    from .sim import load_scenario, scenario_path, simulate
    t0 = time.perf_counter()
    log_ = simulate(load_scenario(scenario_path(WARMUP_SCENARIO)), seed=0,
                    duration_s=WARMUP_DURATION_S).without_truth()
    cfg = default_config()
    with progress.task("compile numba kernels", total=len(WARMUP_ESTIMATORS), unit="estimator") as task:
        for name in WARMUP_ESTIMATORS:
            get_estimator(name).run(log_, cfg)
            task.advance(1)
    entries = []
    for mod, name in ENTRY_KERNELS:
        if not getattr(importlib.import_module(mod), name).signatures:
            raise SlamnavError(f"warm-up did not compile {mod}.{name}")
        entries.append(f"{mod}.{name}")
    # numba has no public accessor for a dispatcher's cache folder
    paths = (getattr(getattr(d, "_cache", None), "_cache_path", None) for d in kernel_dispatchers())
    dirs = sorted({str(p) for p in paths if p is not None})
    seconds = time.perf_counter() - t0
    log.info("numba kernels ready in %.1f s, cache in %s", seconds, ", ".join(dirs))
    return WarmupReport(seconds=seconds, entry_kernels=tuple(entries), cache_dirs=tuple(dirs))
