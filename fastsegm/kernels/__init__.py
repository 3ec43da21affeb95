"""Kernel learners of the method (docs/method.md: FALKON, Minibootstrap, normalisation, box
refinement) in PyTorch, CPU and CUDA, float32 and float64.

FALKON (`Falkon`, with `GaussianKernel` and `FalkonOptions`), the RLS box refiners
(`RLSRefiner`), the Minibootstrap (`minibootstrap`, `NO_MODEL_SCORE`), feature normalisation
(`FeatureNormalizer`), the optional `falkon` library backend (`make_backend`) and model-file
serialisation (`dump_estimator`, `load_estimator`).
"""

from fastsegm.kernels.centers import BalancedCenters, UniformCenters
from fastsegm.kernels.falkon import Falkon
from fastsegm.kernels.falkon_library import LibraryFalkon, make_backend
from fastsegm.kernels.gaussian import GaussianKernel
from fastsegm.kernels.minibootstrap import NO_MODEL_SCORE, minibootstrap
from fastsegm.kernels.normalization import FeatureNormalizer
from fastsegm.kernels.options import FalkonOptions
from fastsegm.kernels.rls import RLSRefiner
from fastsegm.kernels.serialization import dump_estimator, load_estimator
from fastsegm.kernels.validation import NotFittedError

__all__ = [
    "BalancedCenters", "Falkon", "FalkonOptions", "FeatureNormalizer", "GaussianKernel", "LibraryFalkon",
    "NO_MODEL_SCORE", "NotFittedError", "RLSRefiner", "UniformCenters", "dump_estimator", "load_estimator",
    "make_backend", "minibootstrap",
]
