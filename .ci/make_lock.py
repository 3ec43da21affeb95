"""Regenerate environment.lock: exact pins of fastsegm's dependency closure as installed here.

Run after changing pyproject.toml's dependencies and installing them:
    python .ci/make_lock.py > environment.lock
Only the transitive closure of fastsegm[workflow,test] is pinned (not whatever else the machine
has), and the package itself is installed in editable mode by the last line.
"""

import importlib.metadata as md
import re
import sys

from packaging.requirements import Requirement


def closure(root: str, extras: set[str]) -> dict[str, str]:
    pins: dict[str, str] = {}
    todo = [(root, extras)]
    while todo:
        name, wanted = todo.pop()
        dist = md.distribution(name)
        for text in dist.requires or []:
            req = Requirement(text)
            env = {"extra": ""}
            if req.marker is not None and not any(
                    req.marker.evaluate({"extra": e}) for e in (wanted or {""})):
                continue
            if req.marker is not None and not wanted and not req.marker.evaluate(env):
                continue
            key = re.sub(r"[-_.]+", "-", req.name).lower()
            try:
                dep = md.distribution(req.name)
            except md.PackageNotFoundError:
                continue  # an optional dependency whose marker did not exclude it (platform)
            if key not in pins:
                pins[key] = f"{dep.metadata['Name']}=={dep.version}"
                todo.append((req.name, set(req.extras)))
    pins.pop("fastsegm", None)
    return pins


if __name__ == "__main__":
    pins = closure("fastsegm", {"workflow", "test"})
    print("# Exact pins of every dependency of fastsegm (regenerate: python .ci/make_lock.py).")
    print("# torch 2.14.1 / torchvision 0.29.1 are CUDA builds that also run on the CPU.")
    for line in sorted(pins.values(), key=str.lower):
        print(line)
    print("-e .")
    sys.exit(0)
