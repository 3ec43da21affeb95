"""What produced a file: the run's identity (`RunMeta`) and its provenance record.

Every metrics JSON, timing CSV and model file carries a `RunMeta` (the fields the report groups
by) and a provenance dict (resolved config, seed, git revision, library versions, device, date).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.metadata
import platform
import socket
import subprocess
from pathlib import Path
from typing import Any, Mapping

#: Libraries whose versions change results; missing ones are recorded as None.
TRACKED_LIBRARIES = ("torch", "torchvision", "numpy", "scipy", "pycocotools", "scikit-learn",
                     "pandas", "matplotlib", "snakemake", "falkon")


@dataclasses.dataclass(frozen=True)
class RunMeta:
    """Identity of one measured configuration (docs/workflow.md `meta`); None where not applicable.

    run: scale name (micro / tiny / paper); dataset: manifest name; method: the method's name in
    the workflow's methods table (by default the protocol or baseline name, e.g. "ours",
    "ours_serial", "oos", "full"); head: the registered classifier head of a kernel-head method
    (e.g. "falkon", "ridge"), None for the Mask R-CNN baselines; variant: free label (e.g.
    "no_shuffle");
    trial: 0-based trial index; seed: the trial's seed; n_B: Minibootstrap batches;
    budget_s: baseline time budget in seconds; shuffle: image / negative shuffling on or off.
    """

    run: str | None = None
    dataset: str | None = None
    method: str | None = None
    head: str | None = None
    variant: str | None = None
    trial: int | None = None
    seed: int | None = None
    n_B: int | None = None
    budget_s: float | None = None
    shuffle: bool | None = None

    FIELDS = ("run", "dataset", "method", "head", "variant", "trial", "seed", "n_B", "budget_s", "shuffle")

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.FIELDS}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RunMeta":
        """A RunMeta of a subset of FIELDS (missing ones are None: files written before a field
        existed, e.g. `head`, still load). Raises ValueError naming unknown fields."""
        unknown = set(data) - set(cls.FIELDS)
        if unknown:
            raise ValueError(f"unknown meta fields {sorted(unknown)}; expected a subset of {cls.FIELDS}")
        return cls(**{k: data[k] for k in cls.FIELDS if k in data})

    def replace(self, **changes: Any) -> "RunMeta":
        return dataclasses.replace(self, **changes)


def git_revision(repo: str | Path | None = None) -> str | None:
    """The HEAD commit of the repository holding `repo` (default: this package), '+dirty' if modified."""
    cwd = Path(repo) if repo is not None else Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return rev + ("+dirty" if dirty else "")


def library_versions() -> dict[str, str | None]:
    """Installed versions of the libraries in TRACKED_LIBRARIES (None when absent)."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in TRACKED_LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def device_description(device: Any = None) -> str:
    """A human-readable name of the compute device: the CUDA card's name, else the CPU."""
    import torch

    dev = torch.device(device) if device is not None else (
        torch.device("cuda") if torch.cuda.is_available() else torch.device("cpu"))
    if dev.type == "cuda":
        return f"cuda:{torch.cuda.get_device_name(dev)}"
    return f"cpu:{platform.processor() or platform.machine()} x{torch.get_num_threads()} threads"


def collect(config: Mapping[str, Any] | None = None, seed: int | None = None,
            device: Any = None) -> dict[str, Any]:
    """The provenance record of a result: resolved config, seed, git revision, versions, device, date."""
    return {
        "config": dict(config) if config is not None else None,
        "seed": seed,
        "git_revision": git_revision(),
        "versions": library_versions(),
        "device": device_description(device),
        "host": socket.gethostname(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
