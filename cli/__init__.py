"""The ``optnano`` command: a thin shell over the library (installed as ``optnano_cli``)."""

import os

#: thread counts of the BLAS libraries that NumPy and SciPy load, set before either is imported.
#: optnano's matrices are small (state spaces of a few states, QPs of tens of variables): more
#: BLAS threads only wait for each other, and on a busy machine they spin against the other
#: processes (measured on the 2-core machine: the default ``optnano run``'s export step 0.53 s
#: with OpenBLAS's default threads, 0.07 s with one; tuning 1.6 s against 0.7 s).  A value the
#: user set is kept.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")

for _name in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")
