"""The one compilation setting of the project's hot loops, and their one thread setting.

``error_model="numpy"`` lets a division by zero give inf/nan as in NumPy instead of raising, which
removes a branch from every division in the equations of motion; ``inline="always"`` inlines the small
force-term functions into the integrator so that the coefficient struct is not copied on every call
(about 1.5× faster, at the price of a longer first compilation, which ``cache=True`` keeps to once).
"""
import functools
import os
import shutil
import time
from pathlib import Path
from typing import Callable, TypeVar

from numba import config as numba_config
from numba import njit
from numba.misc.appdirs import user_cache_dir
from threadpoolctl import threadpool_limits

from pipeline.package import source_digest

Result = TypeVar("Result")


def kernel_cache_dir() -> Path | None:
    """Where the compiled kernels are cached: a folder named by the digest of every ``pipeline`` source, under
    ``NUMBA_CACHE_DIR`` when it is set, else beside the sources, else in the user's cache; None (Numba's own
    choice) when none is writable.

    Numba keys a cached function on its own file's timestamp alone, and the force terms inlined into the
    integrators come from other files: after an edit to ``pipeline/vehicle/model.py`` the kernel cached for
    ``pipeline/simulate.py`` went on flying the old equations."""
    bases = [os.environ.get("NUMBA_CACHE_DIR"), Path(__file__).resolve().parent / "__pycache__",
             user_cache_dir("lrauv-fdd")]
    for base in filter(None, bases):
        folder = Path(base) / f"numba-{source_digest()}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            for older in folder.parent.glob("numba-*"):  # a day unused: the cache of sources since edited
                if older != folder and time.time() - older.stat().st_mtime > 86400.0:
                    shutil.rmtree(older, ignore_errors=True)
            return folder
    return None


_CACHE = kernel_cache_dir()
if _CACHE is not None:  # read by Numba when each cached function is decorated, below and in every module after
    numba_config.CACHE_DIR = str(_CACHE)

kernel = njit(cache=True, error_model="numpy", inline="always")


def one_blas_thread() -> threadpool_limits:
    """A context in which BLAS and LAPACK run on one thread (`threadpoolctl`).

    Calibration's linear algebra (the least-squares SVD of a Jacobian of some 30,000 rows by a few columns,
    the windows' small QR factors) gains nothing from OpenBLAS's threads: on 2 cores a 6 h calibration took
    11.6 s wall either way, but 22.3 s CPU with them against 11.8 s without, the other core spinning. Where
    missions run side by side (the backfill, the test workers) that spin is taken from the other mission.
    """
    return threadpool_limits(limits=1, user_api="blas")


def on_one_blas_thread(function: Callable[..., Result]) -> Callable[..., Result]:
    """``function`` run inside `one_blas_thread`: applied to the calibration's shared steps (`calibrate.fit`,
    forward selection, structural identification), so that every caller gets it, not only the entry points
    that remember to ask. Nested entries cost about 0.5 ms each and restore the outer limit on exit."""
    @functools.wraps(function)
    def on_one_thread(*args, **kwargs) -> Result:
        with one_blas_thread():
            return function(*args, **kwargs)
    return on_one_thread
