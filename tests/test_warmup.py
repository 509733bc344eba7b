"""``slamnav warmup`` compiles every kernel a run needs: a run after it adds nothing to numba's
cache (a run that compiled would write new cache entries), on the user's path (manifest, text
log, ekf and ekf-rts)."""

import os
import subprocess
import sys

import pytest

from slamnav.sim.textlog_case import write_car_size_log


def _slamnav(env, *args):
    r = subprocess.run([sys.executable, "-m", "slamnav", "-q", *map(str, args)], env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return r.stdout


def _cache_files(d):
    return sorted(p.relative_to(d) for p in d.rglob("*") if p.suffix in (".nbi", ".nbc"))


@pytest.mark.slow
def test_a_run_after_warmup_compiles_nothing(tmp_path):
    cache = tmp_path / "numba-cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = _slamnav(env, "warmup")
    assert "numba kernels ready" in out and str(cache) in out
    warmed = _cache_files(cache)
    assert any(str(p).endswith(".nbc") for p in warmed)
    manifest = write_car_size_log(tmp_path / "log", duration_s=40.0)
    for est in ("ekf", "ekf-rts"):
        _slamnav(env, "run", manifest, "-e", est, "--out", tmp_path / est)
    assert _cache_files(cache) == warmed
