"""models.json: written atomically after the model files, read back with errors naming the file."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fastsegm.model_index import (INDEX_KIND, index_path, model_entry, read_models_index,
                                  write_models_index)
from fastsegm.provenance import RunMeta

META = RunMeta(run="micro", dataset="synth_ycbv", method="ours", head="falkon", trial=0, seed=0, n_B=2,
               shuffle=True)


@pytest.fixture
def folder(tmp_path):
    for name in ("model_nB2.pt", "model_nB3.pt"):
        (tmp_path / name).write_bytes(b"weights")
    return tmp_path


def _entries(folder):
    return [model_entry(folder, folder / "model_nB2.pt", "kernel_heads", META),
            model_entry(folder, folder / "model_nB3.pt", "kernel_heads", META.replace(n_B=3))]


def test_round_trip(folder):
    path = write_models_index(folder, _entries(folder))
    assert path == index_path(folder) == folder / "models.json"
    data = json.loads(path.read_text())
    assert data["kind"] == INDEX_KIND and data["version"] == 1
    assert data["models"][0] == {"name": "model_nB2", "file": "model_nB2.pt", "model_kind": "kernel_heads",
                                 "meta": META.to_dict()}
    entries = read_models_index(path)
    assert [(e["name"], e["path"], e["meta"]["n_B"]) for e in entries] == \
        [("model_nB2", folder / "model_nB2.pt", 2), ("model_nB3", folder / "model_nB3.pt", 3)]
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_an_older_meta_without_head_reads_as_null(folder):
    entry = _entries(folder)[0]
    del entry["meta"]["head"]
    write_models_index(folder, [entry])
    assert read_models_index(folder / "models.json")[0]["meta"]["head"] is None


def test_nothing_is_written_for_a_missing_model_file(folder):
    (folder / "model_nB3.pt").unlink()
    with pytest.raises(FileNotFoundError, match=r"models\[1\]: model file .*model_nB3.pt does not exist"):
        write_models_index(folder, _entries(folder))
    assert not (folder / "models.json").exists()


def test_entry_outside_the_folder_or_of_unknown_kind_is_refused(folder, tmp_path_factory):
    outside = tmp_path_factory.mktemp("elsewhere") / "model.pt"
    outside.write_bytes(b"")
    with pytest.raises(ValueError, match="is not inside the folder"):
        model_entry(folder, outside, "finetuned", META)
    with pytest.raises(ValueError, match="model_kind 'pretrained'"):
        model_entry(folder, folder / "model_nB2.pt", "pretrained", META)


def _write(folder, data):
    path = folder / "models.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


GOOD_ENTRY = {"name": "model_nB2", "file": "model_nB2.pt", "model_kind": "kernel_heads", "meta": {}}


@pytest.mark.parametrize("data, error, message", [
    ("{not json", ValueError, "not valid JSON"),
    ([], ValueError, "expected a JSON object, got list"),
    ({"kind": INDEX_KIND, "version": 1}, ValueError, "missing key 'models'"),
    ({"kind": "other", "version": 1, "models": []}, ValueError, "kind 'other'"),
    ({"kind": INDEX_KIND, "version": 2, "models": []}, ValueError, "version 2"),
    ({"kind": INDEX_KIND, "version": 1, "models": {}}, ValueError, "models must be a list"),
    ({"kind": INDEX_KIND, "version": 1, "models": [{"name": "a"}]}, ValueError,
     r"models\[0\]: missing key\(s\) \['file', 'model_kind', 'meta'\]"),
    ({"kind": INDEX_KIND, "version": 1, "models": [{**GOOD_ENTRY, "meta": {"colour": 1}}]}, ValueError,
     r"models\[0\]: meta: unknown meta fields \['colour'\]"),
    ({"kind": INDEX_KIND, "version": 1, "models": [{**GOOD_ENTRY, "model_kind": "x"}]}, ValueError,
     "model_kind 'x'"),
    ({"kind": INDEX_KIND, "version": 1, "models": [GOOD_ENTRY, GOOD_ENTRY]}, ValueError,
     r"models\[1\]: name 'model_nB2' is listed twice"),
    ({"kind": INDEX_KIND, "version": 1, "models": [{**GOOD_ENTRY, "file": "../model_nB2.pt"}]}, ValueError,
     "must be a path inside"),
    ({"kind": INDEX_KIND, "version": 1, "models": [{**GOOD_ENTRY, "file": "gone.pt"}]}, FileNotFoundError,
     r"model file .*gone.pt does not exist"),
])
def test_bad_index_names_file_and_problem(folder, data, error, message):
    path = _write(folder, data)
    with pytest.raises(error, match=message) as info:
        read_models_index(path)
    assert str(path) in str(info.value)


def test_missing_index_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"models index .*models.json does not exist"):
        read_models_index(tmp_path / "models.json")


def test_the_module_imports_no_torch():
    code = "import sys, fastsegm.model_index; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
