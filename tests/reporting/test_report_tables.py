"""Tables from small synthetic result files: right rows and values, missing data, well-formed output."""

import csv
import io
import re

import pytest

from fastsegm.provenance import RunMeta
from fastsegm.reporting.cells import build_results
from fastsegm.reporting.collect import collect
from fastsegm.reporting.published import load_published, published_results
from fastsegm.reporting.render import Table, latex_escape, to_csv, to_latex, to_markdown, write_table
from fastsegm.reporting.runs import join_runs
from fastsegm.reporting.tables import paper_tables, stream_table
from fastsegm.timing import timing_row, write_timing_csv
from reporting_fakes import metrics_file, paper_methods

PUBLISHED = load_published()
PAPER = published_results(PUBLISHED)


@pytest.fixture
def methods(tmp_path):
    return paper_methods(tmp_path / "config")


def check_markdown(text: str) -> None:
    """Every table block: a header, a separator of the same width, rows of the same width."""
    lines = [line for line in text.splitlines() if line.startswith("|")]
    assert lines, "no table"
    width = None
    for i, line in enumerate(lines):
        cells = re.split(r"(?<!\\)\|", line)[1:-1]
        if re.fullmatch(r"\|(---\|)+", line):
            assert len(cells) == width and i > 0
            continue
        if width is None:
            width = len(cells)
        assert len(cells) == width, line


def check_latex(text: str) -> None:
    """Balanced braces, matched environments, one & fewer than columns on every row."""
    unescaped = re.sub(r"\\[{}]", "", text)
    depth = 0
    for ch in unescaped:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        assert depth >= 0
    assert depth == 0
    stack = []
    for kind, env in re.findall(r"\\(begin|end)\{(\w+\*?)\}", text):
        if kind == "begin":
            stack.append(env)
        else:
            assert stack.pop() == env
    assert not stack
    spec = re.search(r"\\begin\{tabular\}\{([^}]*)\}", text).group(1)
    n_columns = spec.count("c") + spec.count("l")
    body = text.split(r"\begin{tabular}", 1)[1].split(r"\end{tabular}", 1)[0]
    rows = [r for r in body.split("\\\\") if "&" in r]
    assert rows
    for row in rows:
        assert len(re.findall(r"(?<!\\)&", row)) == n_columns - 1, row
    assert re.search(r"(?<!\\)[_%#]", body) is None, "unescaped special character"


def _results(tmp_path, trials=3, skip=()):
    base = RunMeta(run="t", dataset="synth_ycbv", seed=0, shuffle=True)
    rows = []
    values = {"full": 90.0, "output_layers": 80.0, "ours": 82.0}
    for trial in range(trials):
        for method, segm in values.items():
            if (method, trial) in skip:
                continue
            meta = base.replace(method=method, trial=trial, n_B=10 if method == "ours" else None)
            metrics_file(tmp_path, meta, {"mAP50_segm": segm + trial, "mAP50_bbox": segm - 1,
                                          "mAP70_bbox": segm - 10, "mAP70_segm": segm - 20})
            rows.append(timing_row(meta, "finetune" if method != "ours" else "rpn", 100.0 * (trial + 1)))
    write_timing_csv(tmp_path / "t.csv", rows)
    got = collect(tmp_path)
    return build_results(join_runs(got.metrics, got.timings), trials, "test")


def _table(tables, name):
    return next(t for t in tables if t.name == name)


def test_benchmark_table_rows_and_values(tmp_path, methods):
    tables = paper_tables(_results(tmp_path), PAPER, PUBLISHED, methods)
    tab1 = _table(tables, "tab1_benchmark_synth_ycbv")
    assert [(r["row"], r["source"]) for r in tab1.records] == [
        ("full", "this run"), ("full", "paper"), ("output_layers", "this run"), ("output_layers", "paper"),
        ("ours", "this run"), ("ours", "paper")]
    ours = tab1.records[4]
    assert ours["mAP50_segm_mean"] == pytest.approx(83.0)
    assert ours["mAP50_segm_std"] == pytest.approx((2 / 3) ** 0.5)
    assert ours["mAP50_bbox_mean"] == pytest.approx(81.0) and ours["mAP50_bbox_std"] == 0.0
    assert ours["train_time_s_mean"] == pytest.approx(200.0) and ours["train_time_hms"] == "3m 20s"
    assert ours["trials"] == 3 and ours["missing_trials"] == ""
    assert tab1.records[5]["mAP50_segm_mean"] == 83.06 and tab1.records[5]["dataset"] == "ycbv"
    assert tab1.rows[4][:4] == ["Ours", "this run", "3", "81.00 ± 0.00 (n=3)"]
    assert tab1.rows[4][-2:] == ["3m 20s", "200.0 ± 81.6 (n=3)"]
    assert ours["mAP50_segm_n"] == 3
    assert any("YCB-Video (real data; this run: synth_ycbv)" in n for n in tab1.notes)
    assert any("population std (ddof = 0)" in n for n in tab1.notes)
    # The run has no HO-3D counterpart: Tab. II is written for ho3d with '—' in every measured row.
    tab2 = _table(tables, "tab2_benchmark_ho3d")
    assert all(r[2:] == ["—"] * 7 for r, rec in zip(tab2.rows, tab2.records) if rec["source"] == "this run")
    assert tab2.records[1]["mAP50_segm_mean"] == 90.70
    # O-OS was not run: its row shows '—' but the paper's value beside it.
    tab3 = _table(tables, "tab3_rpn_adaptation_synth_ycbv")
    oos = [r for r, rec in zip(tab3.rows, tab3.records) if rec["row"] == "oos"]
    assert oos[0][2:] == ["—"] * 7 and oos[1][4] == "74.44 ± 0.11 (n=3)"


def test_missing_trial_is_flagged_in_the_table(tmp_path, methods):
    tables = paper_tables(_results(tmp_path, skip={("output_layers", 1)}), PAPER, PUBLISHED, methods)
    tab1 = _table(tables, "tab1_benchmark_synth_ycbv")
    row = tab1.rows[2]
    assert row[0] == "Mask R-CNN (output layers)" and row[2] == "2 of 3 (missing trial 1)"
    assert row[4] == "81.00 ± 1.00 (n=2)"  # trials 0 and 2 only
    assert tab1.records[2]["missing_trials"] == "1"
    assert any("2 of 3 (missing trial 1)" in n for n in tab1.notes)


def test_shuffling_table_rows_and_labels(tmp_path, methods):
    tab = _table(paper_tables(_results(tmp_path), PAPER, PUBLISHED, methods), "tabC1_shuffling_synth_ycbv")
    labels = [r[0] for r, rec in zip(tab.rows, tab.records) if rec["source"] == "this run"]
    assert labels == ["1 epoch: Mask R-CNN (full)", "1 epoch: Mask R-CNN (output layers)",
                      "1 epoch, no shuffling: Mask R-CNN (full)", "1 epoch, no shuffling: Mask R-CNN (output layers)",
                      "Ours", "Ours (no Stage-2 shuffle)"]
    # No one-epoch run: the row shows '—' (the multi-epoch run does not stand in for it).
    assert tab.records[0]["mAP50_segm_mean"] is None and tab.rows[0][2:] == ["—"] * 7
    assert tab.records[1 * 2 + 2]["source"] == "this run" and tab.rows[4][2:] == ["—"] * 7


def test_rendered_files_are_well_formed(tmp_path, methods):
    results = _results(tmp_path / "r")
    tables = paper_tables(results, PAPER, PUBLISHED, methods) + [
        stream_table("synth_ycbv", results, PAPER, PUBLISHED, methods)]
    for table in tables:
        paths = write_table(table, tmp_path / "out")
        check_markdown(paths["md"].read_text())
        check_latex(paths["tex"].read_text())
        records = list(csv.DictReader(io.StringIO(paths["csv"].read_text())))
        assert len(records) == len(table.records)


def test_latex_escapes_and_table_shape_errors():
    assert latex_escape("a_b 50% #1 & {x} ± —") == r"a\_b 50\% \#1 \& \{x\} $\pm$ ---"
    with pytest.raises(ValueError, match="row 0 has 1 cells, expected 2"):
        Table("t", "T", ["a", "b"], [["x"]], [])
    table = Table("t_x", "Title_1", ["A", "B|C"], [["x|y", "1 ± 2"]], [{"a": 1}], ["note_1"], {0})
    check_markdown(to_markdown(table))
    check_latex(to_latex(table))
    assert to_csv(table) == "a\n1\n"


def test_row_labels_come_from_the_methods_file(methods):
    assert methods.label("full@no_shuffle") == "1 epoch, no shuffling: Mask R-CNN (full)"
    assert methods.label("full@one_epoch") == "1 epoch: Mask R-CNN (full)"
    assert methods.label("ours@no_shuffle") == "Ours (no Stage-2 shuffle)"
    assert methods.label("ours@random_init") == "Ours (randomly initialised network)"
    assert methods.label("ours@other") == "Ours (other)"
    assert methods.label("mine") == "mine"


def test_all_methods_table_prints_the_coco_crosscheck_and_every_table_the_intervals(tmp_path, methods):
    import json

    base = RunMeta(run="t", dataset="synth_ycbv", seed=0, shuffle=True)
    for trial in range(2):
        meta = base.replace(method="ours", trial=trial, n_B=10)
        path = metrics_file(tmp_path, meta, {"mAP50_segm": 80.0 + trial})
        data = json.loads(path.read_text())
        data.update(coco={"AP50_bbox": 70.0 + trial, "AP50_segm": 71.0, "AP70_bbox": 60.0, "AP70_segm": 50.0},
                    ap_convention="devkit", box_convention="continuous",
                    bootstrap={"resamples": 1000, "seed": 0, "level": 0.95,
                               "intervals": {"mAP50_bbox": [75.0, 85.0], "mAP50_segm": [76.0 + trial, 84.0 + trial],
                                             "mAP70_bbox": [70.0, 90.0], "mAP70_segm": [70.0, 90.0]}})
        path.write_text(json.dumps(data))
    meta = base.replace(method="full", trial=0)
    metrics_file(tmp_path, meta, {"mAP50_segm": 90.0})   # scored with --no-coco --bootstrap 0
    got = collect(tmp_path)
    results = build_results(join_runs(got.metrics, got.timings), 2, "test")
    tables = paper_tables(results, PAPER, PUBLISHED, methods)
    every = _table(tables, "all_methods_synth_ycbv")
    assert every.columns[7:11] == ["COCO AP50 bbox (%)", "COCO AP50 segm (%)", "COCO AP70 bbox (%)",
                                   "COCO AP70 segm (%)"]
    ours = next(r for r, rec in zip(every.rows, every.records) if rec["row"] == "ours" and rec["source"] == "this run")
    assert ours[4] == "80.50 ± 0.50 (n=2) [76.50, 84.50]" and ours[7] == "70.50 ± 0.50 (n=2)"
    record = next(rec for rec in every.records if rec["row"] == "ours" and rec["source"] == "this run")
    assert record["mAP50_segm_ci_low_mean"] == 76.5 and record["coco_AP50_bbox_mean"] == 70.5
    full = next(r for r, rec in zip(every.rows, every.records) if rec["row"] == "full" and rec["source"] == "this run")
    assert full[4] == "90.00 ± 0.00 (n=1)" and full[7] == "—"
    paper_row = next(r for r, rec in zip(every.rows, every.records) if rec["source"] == "paper")
    assert len(paper_row) == len(every.columns) and paper_row[7] == "—"
    assert any("bootstrap 95 % interval" in n for n in every.notes) and any("pycocotools" in n for n in every.notes)
    tab1 = _table(tables, "tab1_benchmark_synth_ycbv")
    assert len(tab1.columns) == 9 and "[76.50, 84.50]" in next(r[4] for r in tab1.rows if r[0] == "Ours")
    check_markdown(to_markdown(every))
    check_latex(to_latex(every))


def test_the_stream_table_shows_the_stream_run_and_the_baseline_nearest_its_time(methods):
    from fastsegm.reporting.cells import Stat
    from reporting_fakes import cell, resultset

    streamed = cell("ours@stream", dataset="synth_ycbv", mAP50_segm=70.0, last_frame_to_model_s=Stat(4.0, 0.5, 3, 4.0),
                    stream_rate_fps=10.0, stream_extraction_fps=19.5, stream_kept_up=1.0,
                    config={"n_B": 2, "variant": "stream"})
    near = cell("full", dataset="synth_ycbv", mAP50_segm=30.0, after_acquisition_s=5.0, config={"budget_s": 5.0})
    far = cell("full", dataset="synth_ycbv", mAP50_segm=60.0, after_acquisition_s=40.0, config={"budget_s": 40.0})
    batch = cell("ours", dataset="synth_ycbv", mAP50_segm=69.0, after_acquisition_s=35.0, config={"n_B": 2})
    results = resultset([streamed], {"full": [near, far], "ours": [batch]}, dataset="synth_ycbv")
    table = stream_table("synth_ycbv", results, PAPER, PUBLISHED, methods)
    ours, full = table.rows[0], next(r for r in table.rows if r[0] == "Mask R-CNN (full)")
    assert ours[2] == "stream at 10 FPS, n_B = 2" and ours[4] == "4.0 ± 0.5 (n=3)"
    assert full[2] == "budget 5 s"  # nearest the stream's 4 s, not the batch point's 35 s
    assert any("frames at 10 FPS, features extracted while they arrive at 19.5" in n
               and "kept up with the rate in every trial" in n for n in table.notes)
    # Without a stream run, the n_B point of the batch sweep stands for the stream setting.
    del results.cells["synth_ycbv"]["ours@stream"]
    table = stream_table("synth_ycbv", results, PAPER, PUBLISHED, methods)
    assert table.rows[0][2] == "n_B = 2" and table.rows[1][2] == "budget 40 s"
    assert not any("features extracted while they arrive" in n for n in table.notes)
