"""beobot_drake: Beobot 2.0 (Siagian, Chang, Itti, JFR 2014) as a multi-rate Drake diagram."""

import os

# Before numpy loads (when this package is imported first, as by the ``beobot`` command
# and the experiment workers): OpenBLAS's worker threads spin on the brain's small matrices
# for ~16 ms of CPU per simulated second (issue 13), and the parallelism of a run is its
# modules' own. A value the user set is kept.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
