"""`fastsegm splits`, `validate`, `export-gt` as the workflow calls them."""

import json

from fastsegm.cli import main


def test_splits_validate_and_export_gt_on_a_bop_folder(bop_root, tmp_path, writers, capsys):
    writers.write_lines(bop_root / "keyframe.txt", ["0048/000002", "0048/000004"])
    manifest = writers.write_manifest(tmp_path, writers.bop_manifest(
        train={"stride": 2}, test={"keyframes": True}, val={"random": 2, "seed": 3}))
    out = tmp_path / "splits"
    assert main(["-q", "splits", "--dataset", str(manifest), "--root", str(bop_root),
                 "--out", str(out)]) == 0
    assert "train=4 val=2 test=2" in capsys.readouterr().out
    assert (out / "test.txt").read_text() == "000048 000002\n000048 000004\n"

    assert main(["-q", "validate", "--dataset", str(manifest), "--root", str(bop_root)]) == 0
    assert "0 problems" in capsys.readouterr().out

    gt = tmp_path / "gt.json"
    assert main(["-q", "export-gt", "--dataset", str(manifest), "--root", str(bop_root),
                 "--split", str(out / "test.txt"), "--out", str(gt)]) == 0
    document = json.loads(gt.read_text())
    assert [image["file_name"] for image in document["images"]] == ["000048 000002",
                                                                     "000048 000004"]


def test_validate_exits_1_and_prints_each_problem(ho3d_root, capsys):
    (ho3d_root / "train" / "SM2" / "meta" / "0000.pkl").write_bytes(b"\x80\x02garbage")
    (ho3d_root / "train" / "SMu1" / "rgb" / "0002.png").write_bytes(b"")
    assert main(["-q", "validate", "--dataset", "ho3d", "--root", str(ho3d_root)]) == 1
    out = capsys.readouterr().out
    assert "SM2/meta/0000.pkl: unreadable pickle" in out
    assert "SMu1/rgb/0002.png: cannot read image" in out
    assert "missing sequences" in out and "3 problems" in out


def test_data_errors_are_printed_without_traceback(tmp_path, capsys):
    code = main(["-q", "splits", "--dataset", "ycbv", "--root", str(tmp_path / "nowhere"),
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("fastsegm splits: error: ")
    assert "nowhere: dataset root not found" in err and "Traceback" not in err
