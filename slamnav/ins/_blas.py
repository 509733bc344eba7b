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
later ``import scipy.linalg`` (the simulator) works as usual and reuses it (as
``from scipy.linalg import cython_blas`` or ``sys.modules``; the package's attribute is not set,
since the package is not imported). The graph's
marginals load LAPACK's ``_flapack`` (``dtrtri``) the same way (:func:`linalg_extension`).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

CYTHON_BLAS = "scipy.linalg.cython_blas"


def linalg_extension(name: str) -> ModuleType | None:
    """The compiled module ``scipy.linalg.<name>`` (``cython_blas``, ``_flapack``: no Python
    code of its package is needed to load it), loaded without running ``scipy/linalg/__init__.py``
    and registered under its own name, or the one already loaded. ``None`` without scipy or
    where the file is not found (the caller then imports it the ordinary way)."""
    full = f"scipy.linalg.{name}"
    if full in sys.modules:
        return sys.modules[full]
    try:
        import scipy
    except ImportError:
        return None
    folder = Path(scipy.__file__).parent / "linalg"
    loader = (importlib.machinery.ExtensionFileLoader, importlib.machinery.EXTENSION_SUFFIXES)
    spec = importlib.machinery.FileFinder(str(folder), loader).find_spec(full)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[full] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[full]
        raise
    return module


def preload_cython_blas() -> bool:
    """Load numba's ``scipy.linalg.cython_blas`` without its package; True when it is in
    ``sys.modules`` (already, or now)."""
    return linalg_extension("cython_blas") is not None
