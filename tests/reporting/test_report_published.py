"""Train-time parsing and the transcription of the paper's numbers."""

import re
from pathlib import Path

import pytest

from fastsegm.reporting.durations import format_hms, parse_hms
from fastsegm.reporting.published import load_published, published_results

PAPER = Path("/work/shared/paper/000_5f50a1ab9c40a310.txt")


def test_parse_and_format_hms_round_trip():
    assert parse_hms("1h 35m 42s") == 5742.0
    assert parse_hms("13m 53s") == 833.0
    assert parse_hms("35m 8s") == 2108.0
    assert parse_hms("20s") == 20.0
    assert format_hms(5742) == "1h 35m 42s"
    assert format_hms(833.4) == "13m 53s"
    assert format_hms(12.34) == "12.3s"
    assert format_hms(None) == "—"
    for text in ("1h 35m 42s", "2h 57m 12s", "24m 42s", "11m 14s"):
        assert format_hms(parse_hms(text)) == text


@pytest.mark.parametrize("bad", ["", "abc", "12 minutes", "1h 2x"])
def test_parse_hms_rejects_malformed(bad):
    with pytest.raises(ValueError, match="is not of the form"):
        parse_hms(bad)


def test_format_hms_rejects_negative():
    with pytest.raises(ValueError, match="negative"):
        format_hms(-1)


def test_published_matches_the_papers_headline_numbers():
    published = load_published()
    bench = published["benchmark"]
    assert bench["ycbv"]["ours"]["mAP50_segm"] == [83.06, 0.92]
    assert bench["ho3d"]["output_layers"]["mAP50_segm"] == [86.11, 0.29]
    assert published["shuffling"]["ho3d"]["full@no_shuffle"]["mAP50_segm"] == [6.53, 2.33]
    assert published["shuffling"]["ycbv"]["output_layers@one_epoch"]["mAP50_segm"] == [79.38, 0.40]
    results = published_results(published)
    assert results.cell("ycbv", "full").stat("train_time_s").mean == 5742.0
    assert results.curves["ycbv"]["ours"][0].stat("mAP50_segm").mean == 82.2


_ROW = re.compile(r"\\multicolumn\{[12]\}\{c\|\}\{(?:\\textbf\{)?([^}]*)\}?\}\s*((?:&\s*[\d.]+\s*\$\\pm\$\s*[\d.]+\s*){4})&\s*([^\\]+)\\\\")
_NAMES = {"Mask R-CNN (full)": "full", "Mask R-CNN (output layers)": "output_layers", "Ours": "ours",
          "Ours Serial": "ours_serial", "O-OS": "oos"}


def _latex_rows(block: str) -> list[tuple[str, list[list[float]], str]]:
    rows = []
    for name, metrics, time in _ROW.findall(block):
        pairs = re.findall(r"([\d.]+)\s*\$\\pm\$\s*([\d.]+)", metrics)
        rows.append((_NAMES[name.strip()], [[float(a), float(b)] for a, b in pairs], time.strip()))
    return rows


@pytest.mark.skipif(not PAPER.exists(), reason="the paper's LaTeX is not on this machine")
def test_published_yaml_matches_the_paper_latex():
    text = PAPER.read_text(encoding="utf-8")
    published = load_published()
    keys = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")
    labels = {"bench_ycbv": "ycbv", "bench_ho3d": "ho3d", "rpn_ycbv_1": "ycbv", "rpn_ho3d_1": "ho3d",
              "rpn_ycbv_2": "ycbv", "rpn_ho3d_2": "ho3d"}
    checked = 0
    for label, dataset in labels.items():
        end = text.index(r"\label{table:" + label + "}")
        block = text[text.rindex(r"\begin{table*}", 0, end):end]
        for method, metrics, time in _latex_rows(block):
            row = published["benchmark"][dataset][method]
            assert [row[k] for k in keys] == metrics, (label, method)
            assert row["train_time"] == time, (label, method)
            checked += 1
    assert checked == 18
    for label, dataset in (("no_shuffling_ycbv", "ycbv"), ("no_shuffling_ho3d", "ho3d")):
        end = text.index(r"\label{table:towards_robot:" + label + "}")
        block = text[text.rindex(r"\begin{table*}", 0, end):end]
        rows = _latex_rows(block)
        assert len(rows) == 5
        names = ["full@one_epoch", "output_layers@one_epoch", "full@no_shuffle", "output_layers@no_shuffle"]
        for name, (method, metrics, time) in zip(names, rows[:4]):
            row = published["shuffling"][dataset][name]
            assert name.startswith(method)
            assert [row[k] for k in keys] == metrics and row["train_time"] == time, name
        assert rows[4][1] == [published["benchmark"][dataset]["ours"][k] for k in keys]


def test_load_published_rejects_a_malformed_entry(tmp_path):
    bad = tmp_path / "published.yaml"
    text = (Path(__file__).parents[2] / "fastsegm" / "reporting" / "published.yaml").read_text()
    bad.write_text(text.replace("mAP50_segm: [83.06, 0.92]", "mAP50_segm: 83.06"))
    with pytest.raises(ValueError, match=r"benchmark\.ycbv\.ours\.mAP50_segm"):
        load_published(bad)
    bad.write_text(text.replace('train_time: "13m 53s"', 'train_time: "soon"'))
    with pytest.raises(ValueError, match=r"ours\.train_time"):
        load_published(bad)
    with pytest.raises(FileNotFoundError):
        load_published(tmp_path / "absent.yaml")
