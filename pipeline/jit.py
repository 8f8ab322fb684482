"""The one compilation setting of the project's hot loops.

``error_model="numpy"`` lets a division by zero give inf/nan as in NumPy instead of raising, which
removes a branch from every division in the equations of motion; ``inline="always"`` inlines the small
force-term functions into the integrator so that the coefficient struct is not copied on every call
(about 1.5× faster, at the price of a longer first compilation, which ``cache=True`` keeps to once).
"""
from numba import njit

kernel = njit(cache=True, error_model="numpy", inline="always")
