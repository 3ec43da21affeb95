"""Settings for every test session."""

import os

# The suite runs on two pytest-xdist workers on two cores (pyproject.toml). torch's default of one
# OpenMP thread per core would put four threads on them, and a thread that waits for a descheduled
# partner spins: on 2 cores the suite ran in 300, 442 and 482 s with one thread per process, in 578
# and 589 s with the default, and in 791 s in one process (2026-12-21). Set here, before torch is imported, it holds for the
# workers and for every process a test starts (CLI steps, the micro DAG's jobs); a step given
# `--threads` still gets its count. Set for `-n 0` sessions too, so that the micro run a session
# keeps for the SLURM test (FASTSEGM_MICRO_RUN_DIR) and the SLURM test's own run see the same
# thread settings.
os.environ.setdefault("OMP_NUM_THREADS", "1")
