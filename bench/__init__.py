"""Work-precision benchmark of the scene solvers (``python -m bench.run``; ``make bench``)."""
