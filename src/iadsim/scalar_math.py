"""An array namespace for one state on Python floats: ``math`` for the elementwise functions
of a scalar that round as numpy's do, numpy for everything else.

The physics functions take an array namespace ``xp`` (numpy, or jax.numpy in the batched
backend).  SciPy's integrators call the vector field with one state at a time, where numpy's
per-call overhead on 0-d values is most of the cost: the same functions evaluated on Python
floats with this namespace are about twice as fast.  ``math`` raises where numpy returns
inf or NaN (overflow, a domain error, a division by zero): :func:`on_floats` evaluates
again with numpy there, so its callers see numpy's values.
"""

import math
import sys

import numpy as np

#: ``math``'s, where they round as numpy's do (measured on 20,000 arguments each; numpy's
#: own exp, arctan and arctan2 differ from the C library's in the last bit, so those stay).
cos, sin, sqrt = math.cos, math.sin, math.sqrt
abs = abs  # noqa: A001 -- the builtin: floats and arrays alike
asarray = np.asarray
stack = np.array


def where(condition, if_true, if_false):
    """``np.where`` of a scalar condition without making arrays."""
    if isinstance(condition, bool | np.bool_):
        return if_true if condition else if_false
    return np.where(condition, if_true, if_false)


def on_floats(function, *arguments):
    """``function(*arguments, xp=<this namespace>)`` with every numpy array argument as a
    list of Python floats (the values of ``function(*arguments)``, bit for bit), or
    ``function(*arguments)`` itself where ``math`` raises."""
    try:
        return function(*(a.tolist() if isinstance(a, np.ndarray) else a for a in arguments),
                        xp=sys.modules[__name__])
    except (ArithmeticError, ValueError):
        return function(*arguments)


def __getattr__(name):
    """Everything else (``exp``, ``arctan2``, ``clip``, ``interp``, ``linalg``, ...) is
    numpy's."""
    return getattr(np, name)
