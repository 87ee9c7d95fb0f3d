"""The study pipeline: a study file read and validated (``study``), its scenes run in tasks on
dask workers or in-process (``execute``, ``cluster`` for HPC job queues), finished tasks kept in a
checkpoint (``checkpoint``), the labelled result assembled and written (``result``), and the
whole run with its progress, resume and interruption (``runner``)."""
