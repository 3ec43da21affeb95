"""Kernel learners of the method (SPEC.md s2-s4): FALKON, RLS box refiners, the Minibootstrap and
feature normalisation, in PyTorch (CPU and CUDA, float32 and float64).
"""

from fastsegm.kernels.falkon import Falkon
from fastsegm.kernels.gaussian import GaussianKernel
from fastsegm.kernels.options import FalkonOptions
