"""tests/conftest.py: the processes a test session starts run torch on one OpenMP thread."""

import os
import subprocess
import sys


def test_a_process_the_tests_start_runs_torch_on_the_sessions_thread_count():
    # "1" from tests/conftest.py, unless the user exported another value before pytest started.
    expected = int(os.environ["OMP_NUM_THREADS"])
    done = subprocess.run([sys.executable, "-c", "import torch; print(torch.get_num_threads())"],
                          capture_output=True, text=True, check=True)
    assert int(done.stdout) == expected
