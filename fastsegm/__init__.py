"""fastsegm: fast instance-segmentation learning with a frozen Mask R-CNN and kernel heads.

Data flows one way: data -> models -> features -> kernels/heads -> protocols|baselines
-> evaluation -> reporting. `timing`, `provenance` and `atomic` are used by all.
"""

import os

# FALKON's fit alternates torch's kernel blocks with scipy's OpenBLAS dsyrk (fastsegm.kernels.
# nystrom). After each call OpenBLAS's threads spin for 2^28 cycles (its default timeout, ~0.1 s)
# before sleeping, and on a 2-core machine they take the cores from torch's threads: measured at
# n = 50k, d = 256, M = 500, the kernel blocks ran 3x slower and the whole fit 1.5x. 2^4 cycles
# (OpenBLAS's minimum) puts them to sleep at once. OpenBLAS reads the variable when it loads, so
# it must be set before scipy.linalg is first imported; a value the user set is kept.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

__version__ = "0.1.0"
