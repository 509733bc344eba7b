"""scipy.linalg's compiled modules loaded without their package (slamnav/ins/_blas.py): the very
modules a later ordinary import finds, with the functions numba and the graph call."""

import subprocess
import sys

_CHECK = """
import sys
from slamnav.ins._blas import linalg_extension, preload_cython_blas
assert preload_cython_blas()
flapack = linalg_extension("_flapack")
assert "scipy.linalg" not in sys.modules, "the package was imported"
assert "dgemm" in sys.modules["scipy.linalg.cython_blas"].__pyx_capi__
import numpy as np
import scipy.linalg, scipy.linalg.lapack
from scipy.linalg import cython_blas
assert scipy.linalg.lapack.dtrtri is flapack.dtrtri
assert cython_blas is sys.modules["scipy.linalg.cython_blas"]
assert np.allclose(scipy.linalg.inv(np.diag([2.0, 4.0])), np.diag([0.5, 0.25]))
R = np.triu(np.arange(1.0, 17.0).reshape(4, 4)) + 4 * np.eye(4)
inv, info = flapack.dtrtri(R, lower=0)
assert info == 0 and np.allclose(inv @ R, np.eye(4), atol=1e-12)
print("ok")
"""


def test_modules_load_without_the_package_and_are_the_ones_scipy_uses():
    r = subprocess.run([sys.executable, "-c", _CHECK], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"
