"""`fastsegm --help` (building the parser of every step) imports neither torch nor pycocotools."""

from __future__ import annotations

import subprocess
import sys


def test_building_the_parser_imports_no_heavy_library():
    code = ("import sys; from fastsegm.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('torch', 'torchvision', 'pycocotools', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_help_lists_every_step():
    out = subprocess.run([sys.executable, "-m", "fastsegm.cli", "--help"], capture_output=True, text=True).stdout
    for step in ("synth", "splits", "pretrain", "extract", "train", "tune", "finetune", "predict", "evaluate",
                 "report", "bench-kernels"):
        assert step in out
