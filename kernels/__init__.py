"""Compiled physics and numerics of the Bertrand et al. (2016) spherical-gel model.

Everything here is a pure ``@njit(cache=True)`` function over floats and arrays the
caller allocates.  The Python layer (``sweep``) validates input and turns integer status
codes into messages.
"""
