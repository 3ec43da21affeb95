"""Manifests: the real ycbv / ho3d manifests, name lookup, schema errors naming file and key."""

import pytest

from fastsegm.data import Manifest, load_manifest
from fastsegm.data.manifest import MANIFESTS_ENV, manifests_dir

YCB_ORDER = ("002_master_chef_can 003_cracker_box 004_sugar_box 005_tomato_soup_can "
             "006_mustard_bottle 007_tuna_fish_can 008_pudding_box 009_gelatin_box "
             "010_potted_meat_can 011_banana 019_pitcher_base 021_bleach_cleanser 024_bowl 025_mug "
             "035_power_drill 036_wood_block 037_scissors 040_large_marker 051_large_clamp "
             "052_extra_large_clamp 061_foam_brick").split()


def test_ycbv_manifest_has_the_21_objects_in_bop_order_and_the_split_specs():
    manifest = load_manifest("ycbv")
    assert isinstance(manifest, Manifest) and manifest.format == "bop"
    assert manifest.classes == {i + 1: name for i, name in enumerate(YCB_ORDER)}
    train = manifest.splits["train"]
    assert train["scenes"] == [*range(0, 48), *range(60, 92)] and train["stride"] == 10
    assert manifest.splits["test"]["keyframes"] is True
    val = manifest.splits["val"]
    assert val["scenes"] == list(range(48, 60)) and val["random"] == 1000
    assert val["exclude_keyframes"] is True


def test_ho3d_manifest_has_the_9_paper_classes_and_the_prefix_map():
    manifest = load_manifest("ho3d")
    assert list(manifest.classes.values()) == [
        "003_cracker_box", "004_sugar_box", "006_mustard_bottle", "010_potted_meat_can",
        "011_banana", "021_bleach_cleanser", "025_mug", "035_power_drill", "037_scissors"]
    prefixes = manifest.section["prefix_classes"]
    assert prefixes["SMu"] == "025_mug" and prefixes["SM"] == "006_mustard_bottle"
    assert prefixes["ND"] == prefixes["MDF"] == "035_power_drill" and len(prefixes) == 14
    assert len(manifest.splits["train"]["sequences"]) == 34
    assert manifest.splits["test"]["sequences"][6] == "SiS1"
    assert manifest.splits["val"]["stride"] == 5 and manifest.section["mask_threshold"] == 100


def test_env_var_overrides_the_manifest_folder(tmp_path, monkeypatch, writers):
    writers.write_manifest(tmp_path, writers.coco_manifest)
    monkeypatch.setenv(MANIFESTS_ENV, str(tmp_path))
    assert manifests_dir() == tmp_path
    assert load_manifest("tiny_coco").classes == {1: "cube", 2: "ball"}


def test_unknown_name_lists_the_available_manifests():
    with pytest.raises(FileNotFoundError, match=r"no manifest named 'nope'.*ho3d.*ycbv"):
        load_manifest("nope")


@pytest.mark.parametrize("change, key", [
    ({"format": "voc"}, "format"),
    ({"classes": {0: "background"}}, "classes.0"),
    ({"classes": {1: "a", 2: "a"}}, "classes"),
    ({"coco": {"annotation": "x.json"}}, "coco.annotation"),
    ({"splits": {"train": {"all": True, "first": 3}}}, "splits.train"),
    ({"splits": {"trian": {"all": True}}}, "splits.trian"),
    ({"splits": {"train": {"all": True, "stride": 0}}}, "splits.train.stride"),
])
def test_schema_errors_name_the_file_and_the_key(tmp_path, writers, change, key):
    path = writers.write_manifest(tmp_path, {**writers.coco_manifest, **change}, name="bad")
    with pytest.raises(ValueError) as error:
        load_manifest(path)
    assert str(path) in str(error.value) and f"key '{key}'" in str(error.value)


def test_prefix_class_must_be_a_manifest_class(tmp_path, writers):
    content = {"name": "h", "format": "ho3d", "classes": {1: "011_banana"},
               "ho3d": {"prefix_classes": {"BB": "011_banana", "MC": "003_cracker_box"}}}
    path = writers.write_manifest(tmp_path, content)
    with pytest.raises(ValueError, match=r"h\.yaml: key 'ho3d\.prefix_classes\.MC'"):
        load_manifest(path)


def test_missing_required_key_and_bad_yaml(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("name: x\nformat: bop\n")
    with pytest.raises(ValueError, match=r"x\.yaml: key 'classes': missing"):
        load_manifest(path)
    path.write_text("name: [unclosed\n")
    with pytest.raises(ValueError, match=r"x\.yaml: not valid YAML"):
        load_manifest(path)
