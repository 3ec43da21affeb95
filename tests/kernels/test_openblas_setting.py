"""Importing fastsegm puts OpenBLAS's idle threads to sleep at once, unless the user chose otherwise."""

from __future__ import annotations

import os
import subprocess
import sys


def _timeout_seen(env_value: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    if env_value is not None:
        env["OPENBLAS_THREAD_TIMEOUT"] = env_value
    code = "import os, fastsegm; print(os.environ['OPENBLAS_THREAD_TIMEOUT'])"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_default_is_the_shortest_spin_and_a_user_value_is_kept():
    assert _timeout_seen(None) == "4"
    assert _timeout_seen("20") == "20"
