"""The one compilation setting of the project's hot loops, and their one thread setting.

``error_model="numpy"`` lets a division by zero give inf/nan as in NumPy instead of raising, which
removes a branch from every division in the equations of motion; ``inline="always"`` inlines the small
force-term functions into the integrator so that the coefficient struct is not copied on every call
(about 1.5× faster, at the price of a longer first compilation, which ``cache=True`` keeps to once).
"""
import functools
from typing import Callable, TypeVar

from numba import njit
from threadpoolctl import threadpool_limits

Result = TypeVar("Result")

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
