"""The methods file: checked on load; it gives labels, order, colours and roles; a method with
another head shows in the tables but never decides a claim; the random-init control is a variant."""

import pytest

from fastsegm.provenance import RunMeta
from fastsegm.reporting.cells import role_view
from fastsegm.reporting.claims import evaluate_claims, load_claims_spec
from fastsegm.reporting.methods import load_methods
from fastsegm.reporting.published import load_published
from fastsegm.reporting.report import build_report
from reporting_fakes import PAPER_METHODS, cell, metrics_file, resultset, tables_of, write_methods

OURS = {"name": "ours", "kind": "protocol", "protocol": "ours", "head": "falkon"}
RIDGE = {"name": "ours_ridge", "label": "Ours (ridge)", "kind": "protocol", "protocol": "ours", "head": "ridge"}


def _load(tmp_path, methods=None, **top):
    return load_methods(write_methods(tmp_path / "m.yaml", methods=methods, **top))


@pytest.mark.parametrize("methods, top, message", [
    ([{**OURS, "colour": "red"}], {}, r"methods\[0\]: unknown key\(s\) \['colour'\]"),
    ([{"name": "ours", "protocol": "ours"}], {}, r"methods\[0\] \(ours\): kind = None"),
    ([{"name": "full", "kind": "baseline"}], {}, r"methods\[0\] \(full\): a baseline method names its baseline"),
    ([{**OURS, "benchmark_n_B": {"synth_ycbv": 0}}], {}, "benchmark_n_B"),
    ([{**OURS, "label": 3}], {}, "label = 3: expected a string"),
    ([OURS, OURS], {}, r"method name\(s\) \['ours'\] listed twice"),
    ([OURS], {"variants": {"no_shuffle": ["full"]}}, r"variants.no_shuffle = \['full'\]"),
    ([OURS], {"variants": {}, "trials": 0}, "trials = 0: expected an integer >= 1"),
    ([OURS], {"variants": {}, "seeds": [1]}, r"unknown key\(s\) \['seeds'\]"),
    ([{**OURS, "name": "a"}, {**OURS, "name": "b"}], {"variants": {}}, "methods 'a' and 'b' both play the paper's 'ours'"),
    ([], {"variants": {}}, "'methods' must be a non-empty list"),
])
def test_bad_methods_file_is_named(tmp_path, methods, top, message):
    with pytest.raises(ValueError, match=message) as info:
        _load(tmp_path, methods, **top)
    assert str(tmp_path / "m.yaml") in str(info.value)


def test_missing_methods_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="absent.yaml does not exist"):
        load_methods(tmp_path / "absent.yaml")


def test_roles_labels_order_and_colours(tmp_path):
    methods = _load(tmp_path, PAPER_METHODS + [RIDGE, {**OURS, "name": "ours_v2", "head": None}])
    assert methods.role_of("ours_ridge") is None and methods.role_cell("ours_ridge@no_shuffle") is None
    assert methods.role_of("full") == "full" and methods.role_of("unlisted") == "unlisted"
    # Two falkon methods with protocol ours: the one named `ours` plays it (no head means the paper's).
    assert methods.method_for("ours") == "ours" and methods.get("ours_v2").role == "ours"
    assert methods.cell_for_role("ours@no_shuffle") == "ours@no_shuffle"
    assert methods.color("ours@no_shuffle") == "tab:blue" and methods.color("ours_ridge") is None
    cells = ["zz", "ours_ridge", "ours@random_init", "ours@one", "ours", "ours@no_shuffle", "full"]
    assert sorted(cells, key=methods.sort_key) == ["full", "ours", "ours@no_shuffle", "ours@random_init",
                                                   "ours@one", "ours_ridge", "zz"]
    assert methods.baselines == {"full", "output_layers", "store_features"}


def test_a_method_named_otherwise_plays_its_role_in_the_claims(tmp_path):
    spec = load_claims_spec()
    renamed = _load(tmp_path, [{**OURS, "name": "kernel_ours"},
                               {"name": "output_layers", "kind": "baseline", "baseline": "output_layers"}],
                    variants={})
    measured = resultset([cell("kernel_ours", mAP50_segm=80.0, train_time_s=100.0),
                          cell("output_layers", mAP50_segm=82.0, train_time_s=1000.0)])
    (claim,) = [c for c in evaluate_claims(role_view(measured, renamed.role_cell), spec, ["ycbv"]) if c.claim == "1"]
    assert claim.status == "holds" and "kernel_ours mAP50_segm 80.00 ± 0.50 (n=3)" in claim.numbers


def test_another_head_is_in_every_table_but_never_changes_a_claim(tmp_path):
    """ours_ridge (protocol ours, head ridge) beats every method here; the claims must not notice."""
    root = tmp_path / "results"
    base = RunMeta(run="tiny", dataset="synth_ycbv", seed=0, shuffle=True)
    values = {("full", None): 90.0, ("output_layers", None): 80.0, ("store_features", None): 79.0,
              ("ours", "falkon"): 82.0, ("ours_serial", "falkon"): 81.0, ("oos", "falkon"): 70.0,
              ("ours_ridge", "ridge"): 97.0}
    for trial in range(3):
        for (method, head), segm in values.items():
            # The paper's n_B of each protocol on YCB-Video: any other would only stand in for it.
            n_B = {"ours_serial": 8, "oos": 15}.get(method, 10) if head else None
            meta = base.replace(method=method, head=head, trial=trial, n_B=n_B)
            metrics_file(root, meta, {"mAP50_segm": segm + trial})
    # The random-init control: the normal run name, variant random_init.
    metrics_file(root, base.replace(method="ours", head="falkon", trial=0, n_B=10, variant="random_init"),
                 {"mAP50_segm": 3.0})
    tables = tables_of(root)
    with_ridge = write_methods(tmp_path / "with.yaml", methods=PAPER_METHODS + [RIDGE])
    without = write_methods(tmp_path / "without.yaml")
    a = build_report(tables, tmp_path / "a", load_methods(with_ridge))
    b = build_report(tables, tmp_path / "b", load_methods(without))
    assert [(c.claim, c.status, c.numbers) for c in a.claims] == [(c.claim, c.status, c.numbers) for c in b.claims]
    highest = next(c for c in a.claims if c.claim == "2").checks[0]
    assert highest.status == "holds" and "ours_ridge" not in highest.numbers   # full is the highest of the roles
    text = (tmp_path / "a" / "report.md").read_text()
    assert "| Ours (ridge) | this run | 3 | 98.00 ± 0.82 (n=3) |" in text
    assert "| ours_ridge | Ours (ridge) | protocol ours | ridge | none |" in text
    all_methods = next(t for t in a.tables if t.name == "all_methods_synth_ycbv")
    labels = [r[0] for r in all_methods.rows]
    # No paper row for a method without a role; the control is its own row, Ours' row is untouched.
    assert labels.count("Ours (ridge)") == 1 and labels.index("Ours (ridge)") > labels.index("O-OS")
    control = all_methods.records[labels.index("Ours (randomly initialised network)")]
    assert control["mAP50_segm_mean"] == 3.0 and control["trials"] == 1
    assert a.measured.cell("synth_ycbv", "ours").stat("mAP50_segm").mean == pytest.approx(83.0)


def test_published_figures_name_each_dataset():
    assert load_published()["figures"] == {"ycbv": "Fig. 6", "ho3d": "Fig. 7"}
