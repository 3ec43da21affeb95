"""Atomic writes: outputs get the user's umask, not mkstemp's 0600; no temporary file is left."""

from __future__ import annotations

import os
import stat

import pytest
import torch

from fastsegm.atomic import atomic_open, atomic_path, current_umask, write_json, write_text


@pytest.fixture
def umask():
    """`os.umask` for one test: the process's umask is restored afterwards."""
    saved = os.umask(0o022)
    os.umask(saved)
    yield os.umask
    os.umask(saved)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_umask_022_gives_0644(tmp_path, umask):
    umask(0o022)
    assert current_umask() == 0o022
    write_text(tmp_path / "a.txt", "x")
    write_json(tmp_path / "b.json", {"a": 1})
    with atomic_path(tmp_path / "c.pt") as tmp:
        torch.save({"w": torch.ones(2)}, tmp)
    for name in ("a.txt", "b.json", "c.pt"):
        assert _mode(tmp_path / name) == 0o644, name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.json", "c.pt"]


def test_umask_077_keeps_files_private(tmp_path, umask):
    umask(0o077)
    assert current_umask() == 0o077
    with atomic_open(tmp_path / "d.csv", "w") as handle:
        handle.write("a,b\n")
    assert _mode(tmp_path / "d.csv") == 0o600


def test_a_failed_write_leaves_neither_file_nor_temporary(tmp_path, umask):
    umask(0o022)
    with pytest.raises(RuntimeError):
        with atomic_open(tmp_path / "e.txt", "w") as handle:
            handle.write("half")
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []


def test_read_and_append_modes_are_refused(tmp_path):
    for mode in ("r", "a"):
        with pytest.raises(ValueError, match="writes whole files"):
            with atomic_open(tmp_path / "f.txt", mode):
                pass
