"""What a whole ``slamnav -q run -e ekf`` (and ``-e batch``) process imports (issue 13, docs/performance.md): none
of the heavy packages the EKF does not need. Read from the process's own ``sys.modules`` when
it exits (an atexit handler: ``slamnav.cli.main`` runs them before ``os._exit``), so that
imports inside functions, at the first kernel call and in the writers all count."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from slamnav.sim.textlog_case import write_car_size_log

#: packages (and subpackages) the ekf run path must not import
NOT_ON_THE_EKF_PATH = ("gtsam", "rerun", "open3d", "pandas", "dask", "matplotlib", "polars",
                       "scipy.stats", "scipy.linalg", "scipy.optimize", "scipy.spatial", "h5py",
                       "pyulog", "pymavlink", "tqdm", "numpy.f2py", "numpy.testing", "typer",
                       "pydantic", "pymap3d", "dateutil")
#: ... and the batch run path (a log without aircraft sensors: no scipy.spatial for their
#: rotations, slamnav/graph/air_window.py)
NOT_ON_THE_BATCH_PATH = ("numba", "rerun", "open3d", "matplotlib", "pandas", "dask", "scipy.spatial",
                         "scipy.stats", "scipy.optimize", "tqdm", "typer", "pydantic")


#: the ``slamnav`` entry point, with sys.modules written to argv[1] at exit
_RUN = ("import atexit, json, runpy, sys; out = sys.argv.pop(1); "
        "atexit.register(lambda: open(out, 'w').write(json.dumps(sorted(sys.modules)))); "
        "atexit.register(lambda: open(out + '.pool', 'w').write("
        "sys.modules['pyarrow'].default_memory_pool().backend_name)); "
        "runpy.run_module('slamnav', run_name='__main__', alter_sys=True)")


def _run_imports(tmp, estimator: str) -> set[str]:
    manifest = write_car_size_log(tmp / "log", duration_s=40.0)
    modules = tmp / "modules.json"
    cmd = [sys.executable, "-c", _RUN, str(modules), "-q", "run", str(manifest), "-e", estimator,
           "--out", str(tmp / "out")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp / "out" / "run.json").is_file()
    # the CLI's allocator choice for pyarrow (slamnav/cli.py main; pyarrow's default: mimalloc)
    assert (tmp / "modules.json.pool").read_text() == "system"
    return set(json.loads(modules.read_text()))


@pytest.fixture(scope="module")
def ekf_run_imports(tmp_path_factory):
    return _run_imports(tmp_path_factory.mktemp("imports"), "ekf")


@pytest.fixture(scope="module")
def batch_run_imports(tmp_path_factory):
    return _run_imports(tmp_path_factory.mktemp("imports_batch"), "batch")


def test_the_trace_is_read(ekf_run_imports):
    """The list holds what the run does import (the control of the test below), numba's BLAS
    module among them."""
    assert {"numpy", "numba", "pyarrow", "slamnav.ekf.filter", "slamnav.pipeline",
            "scipy.linalg.cython_blas"} <= ekf_run_imports


@pytest.mark.parametrize("name", NOT_ON_THE_EKF_PATH)
def test_the_ekf_run_does_not_import(ekf_run_imports, name):
    """``scipy.linalg``: numba's BLAS module ``scipy.linalg.cython_blas`` is loaded without its
    package (slamnav/ins/_blas.py); numba's own import would bring the whole package."""
    hits = {m for m in ekf_run_imports if m == name or m.startswith(name + ".")}
    assert sorted(hits - {"scipy.linalg.cython_blas"}) == []


def test_the_batch_trace_is_read(batch_run_imports):
    assert {"numpy", "gtsam", "pyarrow", "slamnav.graph.air_window", "click"} <= batch_run_imports


@pytest.mark.parametrize("name", NOT_ON_THE_BATCH_PATH)
def test_the_batch_run_does_not_import(batch_run_imports, name):
    assert sorted(m for m in batch_run_imports if m == name or m.startswith(name + ".")) == []
