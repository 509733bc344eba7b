"""The BLAS of the compiled kernels, without the import of the ``scipy.linalg`` package.

Numba's matrix products (``@`` in a kernel) call the BLAS that scipy exports in the extension
module ``scipy.linalg.cython_blas``: on its first compile or cache load, numba imports that
module (``numba.np.linalg.ensure_blas``), and its C helpers look the functions up in it by name
at run time. A plain ``import scipy.linalg.cython_blas`` first runs ``scipy/linalg/__init__.py``,
which imports the whole of ``scipy.linalg`` and, through scipy's array-API layer, numpy's lazy
submodules (``numpy.f2py``, ``numpy.testing``): 0.3-0.7 s and ~13 MB on every run, for a module
that needs none of them (docs/performance.md).

:func:`preload_cython_blas` loads the one extension module itself, from scipy's own folder and
under its own name, so that numba finds it in ``sys.modules``. It is the same compiled file
numba would load: the kernels call the same functions and their results are bit-identical. A
later ``import scipy.linalg`` (the simulator, the graph) works as usual and reuses it.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

CYTHON_BLAS = "scipy.linalg.cython_blas"


def preload_cython_blas() -> bool:
    """Load ``scipy.linalg.cython_blas`` without its package; True when it is in ``sys.modules``
    (already, or now). Without scipy, or where the file is not found, nothing is done and
    numba's own import (and its own error) stands."""
    if CYTHON_BLAS in sys.modules:
        return True
    try:
        import scipy
    except ImportError:
        return False
    folder = Path(scipy.__file__).parent / "linalg"
    loader = (importlib.machinery.ExtensionFileLoader, importlib.machinery.EXTENSION_SUFFIXES)
    spec = importlib.machinery.FileFinder(str(folder), loader).find_spec(CYTHON_BLAS)
    if spec is None or spec.loader is None:
        return False
    module = importlib.util.module_from_spec(spec)
    sys.modules[CYTHON_BLAS] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[CYTHON_BLAS]
        raise
    return True
