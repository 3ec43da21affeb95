"""fastsegm: fast instance-segmentation learning with a frozen Mask R-CNN and kernel heads.

Data flows one way: data -> models -> features -> kernels/heads -> protocols|baselines
-> evaluation -> reporting. `timing`, `provenance` and `atomic` are used by all.
"""

__version__ = "0.1.0"
