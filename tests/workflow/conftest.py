"""The micro DAG, run once per test session from a copy of the workflow in a temporary folder.

`micro_run` runs `snakemake --cores 2 --configfile workflow/config/micro.yaml` there (about 2-3
minutes on 2 cores) and gives (workdir, plan, seconds); the DAG tests and the SLURM profile test
(its local reference) share it.

FASTSEGM_MICRO_RUN_DIR=DIR keeps the run in DIR instead, and a later test session reuses it when
the sources that made it (the workflow files and the fastsegm package) are byte for byte the
same: CI runs the README's test command, then the SLURM test in a second session, and the
SLURM test's local reference need not be computed twice.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fastsegm.plan import Plan

REPO = Path(__file__).resolve().parents[2]
MICRO = "workflow/config/micro.yaml"
#: What a run needs from the repository: the DAG, its configs / profiles / schemas, the manifests.
WORKFLOW_FILES = ("Snakefile", "workflow", "data_manifests")
TIMEOUT_S = int(os.environ.get("FASTSEGM_MICRO_DAG_TIMEOUT", "900"))


def copy_workflow(dest: Path) -> Path:
    """A fresh working directory with what the DAG needs from the repository."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in WORKFLOW_FILES:
        source = REPO / name
        (shutil.copytree if source.is_dir() else shutil.copy2)(source, dest / name)
    return dest


def checkout_env() -> dict[str, str]:
    """The environment for a run in a copied working directory: `fastsegm` (the rules' shell
    commands and common.smk's import) comes from this checkout, whatever else is installed."""
    path = os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))
    return {**os.environ, "PYTHONPATH": path}


def snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "snakemake", "--cores", "2", *args]
    done = subprocess.run(command, cwd=workdir, capture_output=True, text=True, timeout=TIMEOUT_S,
                          env=checkout_env())
    if check and done.returncode != 0:
        pytest.fail(f"{' '.join(command)} exited with {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    return done


def planned_jobs(workdir: Path, *args: str) -> dict[str, int]:
    """The jobs a dry run would run: rule name -> count (from Snakemake's job stats table)."""
    out = snakemake(workdir, "-n", *args).stdout
    if "Nothing to be done" in out:
        return {}
    table = out[out.index("Job stats:"):]
    jobs = {}
    for line in table.splitlines()[3:]:
        parts = line.split()
        if not parts or parts[0] == "total":
            break
        jobs[parts[0]] = int(parts[1])
    return jobs


def sources_digest() -> str:
    """SHA-256 over the files a micro run is made from: the workflow files and the package."""
    digest = hashlib.sha256()
    files = [REPO / "Snakefile"] + [p for name in ("workflow", "data_manifests", "fastsegm")
                                    for p in sorted((REPO / name).rglob("*"))]
    for path in files:
        if path.is_file() and "__pycache__" not in path.parts:
            digest.update(str(path.relative_to(REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def pytest_collection_modifyitems(items):
    """The tests that read the micro run go to one pytest-xdist worker (`--dist loadgroup`,
    pyproject.toml): the run is a session fixture, so two workers would run the DAG twice, and the
    tests that change it (a deleted model, a changed setting) must see each other's changes in
    order."""
    for item in items:
        if "micro_run" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("micro_run"))


#: Written into a kept micro run's folder once its run succeeded: the sources' digest and the time.
STAMP = "micro_run.json"


def kept_run(workdir: Path, digest: str) -> float | None:
    """The wall time of the complete run kept in `workdir` from these sources, else None."""
    try:
        stamp = json.loads((workdir / STAMP).read_text())
    except (OSError, ValueError):
        return None
    return float(stamp["seconds"]) if stamp.get("sources") == digest else None


@pytest.fixture(scope="session")
def micro_run(tmp_path_factory):
    kept = os.environ.get("FASTSEGM_MICRO_RUN_DIR")
    digest = sources_digest()
    if kept and (seconds := kept_run(Path(kept), digest)) is not None:
        workdir = Path(kept)
    else:
        if kept:
            shutil.rmtree(kept, ignore_errors=True)
        workdir = copy_workflow(Path(kept) if kept else tmp_path_factory.mktemp("micro_dag"))
        began = time.perf_counter()
        snakemake(workdir, "--configfile", MICRO)
        seconds = time.perf_counter() - began
        (workdir / STAMP).write_text(json.dumps({"sources": digest, "seconds": seconds}))
    plan = Plan(yaml.safe_load((workdir / MICRO).read_text()))
    return workdir, plan, seconds
