"""write_synthetic and `fastsegm synth`: determinism, subsets, replacing, bad input."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from fastsegm.cli import main
from fastsegm.data.synth import DATASETS, write_synthetic
from fastsegm.data.synth.generate import INFO_FILE


def _digests(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_rerun_is_byte_identical(micro_root, tmp_path):
    roots = write_synthetic(tmp_path, scale="micro", seed=0, progress=False)
    assert set(roots) == set(DATASETS)
    again, first = _digests(tmp_path), _digests(micro_root)
    assert again == first and len(first) > 500


def test_only_writes_the_same_subset_and_seed_changes_it(micro_root, tmp_path):
    write_synthetic(tmp_path / "a", scale="micro", seed=0, only=["synth_feature"], progress=False)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["synth_feature"]
    assert _digests(tmp_path / "a" / "synth_feature") == _digests(micro_root / "synth_feature")
    write_synthetic(tmp_path / "b", scale="micro", seed=1, only=["synth_feature"], progress=False)
    assert _digests(tmp_path / "b" / "synth_feature") != _digests(micro_root / "synth_feature")


def test_rewrite_replaces_own_folder_and_leaves_no_staging(tmp_path):
    write_synthetic(tmp_path, scale="micro", seed=0, only=["synth_feature"], progress=False)
    (tmp_path / ".synth_feature.partial").mkdir()  # as an interrupted run leaves it
    (tmp_path / "synth_feature" / "stale.txt").write_text("old")
    write_synthetic(tmp_path, scale="micro", seed=1, only=["synth_feature"], progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["synth_feature"]
    assert not (tmp_path / "synth_feature" / "stale.txt").exists()
    assert '"seed": 1' in (tmp_path / "synth_feature" / INFO_FILE).read_text()


def test_refuses_to_replace_a_foreign_folder(tmp_path):
    (tmp_path / "synth_ycbv").mkdir()
    (tmp_path / "synth_ycbv" / "precious.txt").write_text("keep me")
    with pytest.raises(ValueError, match=r"synth_ycbv: exists and was not written by `fastsegm synth`"):
        write_synthetic(tmp_path, scale="micro", only=["synth_ycbv"], progress=False)
    assert (tmp_path / "synth_ycbv" / "precious.txt").read_text() == "keep me"
    assert not (tmp_path / ".synth_ycbv.partial").exists()


@pytest.mark.parametrize("kwargs, message", [
    ({"scale": "huge"}, r"unknown synthetic scale 'huge'; known: \['micro', 'tiny'\]"),
    ({"scale": "micro", "only": ["synth_coco"]}, r"unknown synthetic data set\(s\) \['synth_coco'\]"),
    ({"scale": "micro", "only": []}, r"unknown synthetic data set\(s\) \[\]"),
])
def test_bad_arguments(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        write_synthetic(tmp_path, progress=False, **kwargs)
    assert not any(tmp_path.iterdir())


def test_cli_writes_and_reports_errors(tmp_path, capsys):
    assert main(["-q", "synth", "--scale", "micro", "--out", str(tmp_path), "--only", "synth_feature"]) == 0
    assert "synth_feature: " in capsys.readouterr().out
    (tmp_path / "synth_ho3d").mkdir()
    assert main(["-q", "synth", "--scale", "micro", "--out", str(tmp_path), "--only", "synth_ho3d"]) == 2
    assert "fastsegm synth: error: " in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["synth", "--scale", "micro", "--out", str(tmp_path), "--only", "synth_feature,nope"])
    assert "unknown data set(s) ['nope']" in capsys.readouterr().err
