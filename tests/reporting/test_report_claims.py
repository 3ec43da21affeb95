"""The claims engine decides each claim both ways, and finds the paper's own numbers holding."""

import pytest

from fastsegm.reporting.cells import Stat
from fastsegm.reporting.claims import FAILS, HOLDS, NOT_RUN, PARTIAL, evaluate_claims, load_claims_spec
from fastsegm.reporting.published import load_published, published_results
from reporting_fakes import cell, resultset

SPEC = load_claims_spec()


def _claim(results, claim_id, dataset="ycbv"):
    return next(c for c in evaluate_claims(results, SPEC, [dataset]) if c.claim == claim_id)


def _seg(name, segm, time=None, std=0.5, **kw):
    values = {"mAP50_segm": segm}
    if time is not None:
        values["train_time_s"] = time
    return cell(name, std=std, **values, **kw)


@pytest.mark.parametrize("ours, ol, status", [
    ((80.0, 100.0), (82.0, 1000.0), HOLDS),     # -2 points at 10x less time
    ((78.0, 100.0), (82.0, 1000.0), FAILS),     # -4 points
    ((83.0, 300.0), (82.0, 1000.0), FAILS),     # only 3.3x faster
])
def test_claim_1(ours, ol, status):
    results = resultset([_seg("ours", *ours), _seg("output_layers", *ol)])
    assert _claim(results, "1").status == status


EVERY_OTHER = {"ours": 83.0, "ours_serial": 84.0, "oos": 75.0, "output_layers": 80.0, "store_features": 79.0}


@pytest.mark.parametrize("full, others, ratio_ok, status", [
    (90.0, dict(EVERY_OTHER), True, HOLDS),
    (83.5, dict(EVERY_OTHER), True, FAILS),
    (90.0, {"ours": 83.0, "ours_serial": 84.0, "oos": 75.0}, True, PARTIAL),  # two baselines without data
    (83.5, {"ours": 83.0, "ours_serial": 84.0}, True, FAILS),                  # beaten by one with data
    (90.0, {"ours": 83.0}, False, FAILS),
])
def test_claim_2(full, others, ratio_ok, status):
    cells = [_seg("full", full, 1000.0 if ratio_ok else 150.0), _seg("ours", others.pop("ours"), 100.0)]
    cells += [_seg(name, value) for name, value in others.items()]
    assert _claim(resultset(cells), "2").status == status


def test_claim_2_needs_another_method():
    claim = _claim(resultset([_seg("full", 90.0, 1000.0)]), "2")
    assert claim.status == NOT_RUN and claim.checks[0].status == NOT_RUN


def test_highest_against_one_comparator_is_partial_never_holds():
    """Full above Ours alone says nothing of the four others: partial, and the claim too."""
    claim = _claim(resultset([_seg("full", 90.0, 1000.0), _seg("ours", 83.0, 100.0)]), "2")
    highest, ratio = claim.checks
    assert highest.status == PARTIAL and ratio.status == HOLDS and claim.status == PARTIAL
    assert "undecided against the others: no data for ours_serial; no data for oos" in highest.numbers


@pytest.mark.parametrize("ours, oos, std, status", [
    ((80.0, 100.0), (75.0, 90.0), 0.5, HOLDS),
    ((80.0, 100.0), (79.5, 90.0), 0.5, FAILS),   # within the 1-point floor
    ((80.0, 100.0), (77.5, 90.0), 3.0, FAILS),   # within the larger std
    ((80.0, 200.0), (75.0, 90.0), 0.5, FAILS),   # > 1.5x slower
])
def test_claim_3_uses_the_larger_std_as_tolerance(ours, oos, std, status):
    results = resultset([_seg("ours", *ours, std=std), _seg("oos", *oos, std=0.1)])
    assert _claim(results, "3").status == status


@pytest.mark.parametrize("serial, ours, status", [
    ((79.5, 200.0), (80.0, 100.0), HOLDS),
    ((78.0, 200.0), (80.0, 100.0), FAILS),
    ((81.0, 90.0), (80.0, 100.0), FAILS),
])
def test_claim_4(serial, ours, status):
    results = resultset([_seg("ours_serial", *serial), _seg("ours", *ours)])
    assert _claim(results, "4").status == status


def _stream_results(full_segm_near, full_segm_far=95.0):
    ours_pts = [cell("ours", mAP50_segm=80.0, after_acquisition_s=20.0, config={"n_B": 2}),
                cell("ours", mAP50_segm=83.0, after_acquisition_s=60.0, config={"n_B": 10})]
    full_pts = [cell("full", mAP50_segm=full_segm_near, after_acquisition_s=25.0, config={"budget_s": 25.0}),
                cell("full", mAP50_segm=full_segm_far, after_acquisition_s=400.0, config={"budget_s": 400.0})]
    ol_pts = [cell("output_layers", mAP50_segm=30.0, after_acquisition_s=15.0, config={"budget_s": 15.0})]
    sf_pts = [cell("store_features", mAP50_segm=40.0, after_acquisition_s=22.0, config={"budget_s": 20.0})]
    return resultset([], {"ours": ours_pts, "full": full_pts, "output_layers": ol_pts, "store_features": sf_pts})


def test_claim_5_compares_with_the_nearest_budget_both_ways():
    holds = _claim(_stream_results(50.0), "5")
    assert holds.status == HOLDS
    assert "full (budget 25 s, median 25.0 s): 50.00" in holds.numbers
    assert "output_layers (budget 15 s, median 15.0 s)" in holds.numbers
    assert _claim(_stream_results(81.0), "5").status == FAILS


def test_claim_5_uses_the_stream_run_and_its_time_from_the_last_frame():
    results = _stream_results(50.0)
    # The stream run (n_B = 2): 82 points, ready a median 390 s after its last frame: its nearest
    # full point is the 400 s one (95), so the claim fails where the batch point's 20 s held.
    streamed = cell("ours@stream", mAP50_segm=82.0, after_acquisition_s=5.0,
                    last_frame_to_model_s=Stat(390.0, 1.0, 3, 390.0), config={"n_B": 2, "variant": "stream"})
    results.cells["ycbv"]["ours@stream"] = streamed
    claim = _claim(results, "5")
    assert claim.status == FAILS
    assert "ours@stream n_B = 2 at a median 390.0 s after the stream's last frame: 82.00" in claim.numbers
    assert "full (budget 400 s, median 400.0 s)" in claim.numbers
    # A stream run at another n_B is not the stream setting's point: the sweep's n_B = 2 decides.
    results.cells["ycbv"]["ours@stream"] = cell("ours@stream", mAP50_segm=82.0, last_frame_to_model_s=390.0,
                                                config={"n_B": 3, "variant": "stream"})
    assert _claim(results, "5").status == HOLDS


def test_claim_5_against_one_baseline_is_partial_never_holds():
    results = _stream_results(50.0)
    del results.curves["ycbv"]["output_layers"], results.curves["ycbv"]["store_features"]
    claim = _claim(results, "5")
    assert claim.status == PARTIAL and claim.checks[0].status == PARTIAL
    assert "undecided against output_layers, store_features" in claim.numbers
    results.curves["ycbv"]["full"][0] = cell("full", mAP50_segm=81.0, after_acquisition_s=25.0,
                                             config={"budget_s": 25.0})
    assert _claim(results, "5").status == FAILS  # beaten by the one baseline with data: decided


def test_claim_5_skips_a_budget_point_without_timing_rows():
    """The point has no time (its budget is not its time): the nearest timed point decides."""
    results = _stream_results(50.0)
    results.curves["ycbv"]["full"][0] = cell("full", mAP50_segm=10.0, config={"budget_s": 20.0})
    claim = _claim(results, "5")
    assert "full (budget 400 s" in claim.numbers and claim.status == FAILS  # 80 < 95 at 400 s


def test_times_are_compared_by_their_median():
    """Claim 1's time check: Ours' median 100 s is 1/10 of output layers' although one trial took 900 s."""
    ours = cell("ours", mAP50_segm=80.0, train_time_s=Stat(366.7, 377.1, 3, 100.0), std=0.5)
    ol = cell("output_layers", mAP50_segm=82.0, train_time_s=1000.0, std=0.5)
    claim = _claim(resultset([ours, ol]), "1")
    assert claim.status == HOLDS and "median 100.00 s (mean 366.70" in claim.numbers


def test_a_verdict_on_one_trial_says_n_1():
    one = [cell("ours", mAP50_segm=80.0, train_time_s=100.0, n=1),
           cell("output_layers", mAP50_segm=82.0, train_time_s=1000.0, n=1)]
    claim = _claim(resultset(one), "1")
    assert claim.status == HOLDS and claim.n == 1 and claim.verdict == "holds (n = 1)"
    assert claim.numbers.endswith("[holds (n = 1)]")
    three = _claim(resultset([_seg("ours", 80.0, 100.0), _seg("output_layers", 82.0, 1000.0)]), "1")
    assert three.n == 3 and three.verdict == "holds"


def test_a_stand_in_cell_decides_nothing():
    """Ours' benchmark row filled by the sweep's largest n_B: claim 1 is not run, not held."""
    ours = cell("ours", mAP50_segm=80.0, train_time_s=100.0,
                stand_in="n_B = 15 stands in (the largest of the sweep [2, 15]; ...)")
    claim = _claim(resultset([ours, _seg("output_layers", 82.0, 1000.0)]), "1")
    assert claim.status == NOT_RUN and "ours was not run (n_B = 15 stands in" in claim.numbers
    full = cell("full", mAP50_segm=90.0, train_time_s=1000.0, stand_in="the largest budget (60 s) stands in")
    claim = _claim(resultset([full, *(_seg(name, value) for name, value in EVERY_OTHER.items())]), "2")
    assert {c.status for c in claim.checks} == {NOT_RUN}


def test_claim_5_not_run_without_n_B_2_or_baseline_curves():
    results = _stream_results(50.0)
    results.curves["ycbv"]["ours"] = results.curves["ycbv"]["ours"][1:]
    assert _claim(results, "5").status == NOT_RUN
    results = _stream_results(50.0)
    for baseline in ("full", "output_layers", "store_features"):
        del results.curves["ycbv"][baseline]
    assert _claim(results, "5").status == NOT_RUN


def _shuffle_results(full_drop, ol_drop, ours_gap):
    return resultset([_seg("full@one_epoch", 90.0), _seg("full@no_shuffle", 90.0 - full_drop),
                      _seg("output_layers@one_epoch", 80.0), _seg("output_layers@no_shuffle", 80.0 - ol_drop),
                      _seg("ours", 83.0), _seg("ours@no_shuffle", 83.0 - ours_gap)])


@pytest.mark.parametrize("drops, status", [
    ((40.0, 12.0, 0.5), HOLDS),
    ((40.0, 8.0, 0.5), FAILS),     # output layers loses < 10 points
    ((40.0, 12.0, 2.5), FAILS),    # Ours without the Stage-2 shuffle drops more than tol
])
def test_claim_6(drops, status):
    assert _claim(_shuffle_results(*drops), "6").status == status


@pytest.mark.parametrize("gap, status", [(0.8, HOLDS), (1.6, FAILS), (-0.9, HOLDS)])
def test_claim_7(gap, status):
    results = resultset([_seg("ours", 80.0), _seg("ours@incremental", 80.0 - gap)])
    assert _claim(results, "7").status == status


def test_every_claim_is_not_run_without_data():
    assert {c.status for c in evaluate_claims(resultset([]), SPEC, ["ycbv"])} == {NOT_RUN}


def test_published_numbers_satisfy_claims_1_to_5_and_the_baseline_half_of_6():
    claims = evaluate_claims(published_results(load_published()), SPEC)
    status = {(c.dataset, c.claim): c for c in claims}
    for dataset in ("ycbv", "ho3d"):
        for claim_id in ("1", "3", "4"):
            assert status[(dataset, claim_id)].status == HOLDS, (dataset, claim_id, status[(dataset, claim_id)].numbers)
        # The paper gives no store-features mAP: full above every method it reports, undecided on that one.
        two = status[(dataset, "2")]
        assert two.status == PARTIAL and [c.status for c in two.checks] == [PARTIAL, HOLDS]
        assert "no data for store_features" in two.numbers
        six = status[(dataset, "6")]
        baseline_checks = [c for c in six.checks if "@no_shuffle" in c.description and "ours" not in c.description]
        assert len(baseline_checks) == 2 and all(c.status == HOLDS for c in baseline_checks)
        assert six.status == PARTIAL  # the paper has no Ours run without the Stage-2 shuffle
        assert status[(dataset, "7")].status == NOT_RUN
    # ~82.2 vs ~53.9 for full at ~20 s; the paper reads no stream number off the other baselines.
    assert status[("ycbv", "5")].status == PARTIAL and "undecided against output_layers" in status[("ycbv", "5")].numbers
    assert status[("ho3d", "5")].status == NOT_RUN  # the paper writes no HO-3D stream numbers
    assert "83.06" in status[("ycbv", "1")].numbers and "81.70" in status[("ycbv", "1")].numbers


def _spec_file(tmp_path, check):
    path = tmp_path / "claims.yaml"
    path.write_text("claims:\n  - id: x\n    text: t\n    checks:\n      - " + check + "\n")
    return path


@pytest.mark.parametrize("check, message", [
    ("{kind: guess}", "kind must be one of"),
    ("{kind: compare, left: {cell: ours, value: mAP50_segm}, op: '=>', right: {cell: oos, value: mAP50_segm}}",
     "op '=>' is not one of"),
    ("{kind: compare, left: {cell: ours, value: segm50}, right: {cell: oos, value: mAP50_segm}}",
     "left must be"),
    ("{kind: compare, left: {cell: ours, value: mAP50_segm}, right: {cell: oos, value: mAP50_segm}, offset: lots}",
     "offset must be"),
    ("{kind: highest, cell: full, value: mAP50_segm, among: []}", "among must be a non-empty list"),
    ("{kind: stream, cell: ours, value: mAP50_segm, baselines: [full]}", "stream needs an integer n_B"),
])
def test_malformed_claims_file_names_the_check(tmp_path, check, message):
    with pytest.raises(ValueError, match=message) as info:
        load_claims_spec(_spec_file(tmp_path, check))
    assert "claims[0] (id x).checks[0]" in str(info.value)


def test_for_each_expands_and_a_custom_tolerance_applies(tmp_path):
    path = tmp_path / "claims.yaml"
    path.write_text("tolerance: {floor: 5, std: none}\nclaims:\n  - id: w\n    text: t\n    checks:\n"
                    "      - {kind: within, for_each: [a, b], left: {cell: '{method}', value: mAP50_segm},"
                    " right: {cell: ours, value: mAP50_segm}}\n")
    spec = load_claims_spec(path)
    assert [c["left"]["cell"] for c in spec["claims"][0]["checks"]] == ["a", "b"]
    results = resultset([_seg("ours", 80.0, std=9.0), _seg("a", 76.0), _seg("b", 74.0)])
    (claim,) = evaluate_claims(results, spec, ["ycbv"])
    assert [c.status for c in claim.checks] == [HOLDS, FAILS]


# --- checks marked `interval: disjoint` ---------------------------------------------------------

def _ci(name, segm, low, high, time=None, **kw):
    """A cell with mAP50_segm and its bootstrap interval (None bounds: no interval)."""
    values = {"mAP50_segm": segm}
    if low is not None:
        values.update(mAP50_segm_ci_low=low, mAP50_segm_ci_high=high)
    if time is not None:
        values["train_time_s"] = time
    return cell(name, std=0.5, **values, **kw)


@pytest.mark.parametrize("oos_interval, status, says", [
    ((70.0, 74.0), HOLDS, "intervals ours [77.00, 83.00] above oos [70.00, 74.00]"),
    ((72.0, 78.0), FAILS, "within the test-set sampling error"),
    ((None, None), HOLDS, "no bootstrap interval for oos: decided on the means"),
])
def test_claim_3_needs_disjoint_intervals_where_there_are_some(oos_interval, status, says):
    results = resultset([_ci("ours", 80.0, 77.0, 83.0, 100.0), _ci("oos", 75.0, *oos_interval, 90.0)])
    claim = _claim(results, "3")
    assert claim.status == status and claim.checks[0].status == status and says in claim.numbers


def test_claim_2_highest_needs_its_interval_above_every_other():
    others = [_ci(name, 60.0, 55.0, 65.0) for name in ("ours_serial", "output_layers", "store_features")]
    cells = [_ci("full", 90.0, 87.0, 93.0, 1000.0), _ci("ours", 83.0, 80.0, 86.0, 100.0),
             _ci("oos", 75.0, 60.0, 88.0), *others]   # oos: lower mean, but an interval reaching into full's
    claim = _claim(resultset(cells), "2")
    assert claim.checks[0].status == FAILS and "overlap oos [60.00, 88.00]" in claim.checks[0].numbers
    cells[2] = _ci("oos", 75.0, 70.0, 80.0)
    assert _claim(resultset(cells), "2").status == HOLDS
    # Without every comparator the check is partial, and overlapping intervals still fail it.
    assert _claim(resultset(cells[:3]), "2").checks[0].status == PARTIAL
    cells[2] = _ci("oos", 75.0, 60.0, 88.0)
    assert _claim(resultset(cells[:3]), "2").checks[0].status == FAILS


def _set_interval(target, low, high):
    target.values.update(mAP50_segm_ci_low=Stat(low, 0.0, 3), mAP50_segm_ci_high=Stat(high, 0.0, 3))


def test_claim_5_stream_needs_disjoint_intervals_with_each_nearest_baseline():
    results = _stream_results(50.0)
    _set_interval(results.curves["ycbv"]["ours"][0], 76.0, 84.0)
    _set_interval(results.curves["ycbv"]["full"][0], 45.0, 77.0)
    claim = _claim(results, "5")
    assert claim.status == FAILS and "overlap full" in claim.numbers
    assert "no bootstrap interval for output_layers" in claim.numbers


def test_claim_6_drop_needs_disjoint_intervals():
    results = _shuffle_results(40.0, 12.0, 0.5)
    _set_interval(results.cells["ycbv"]["output_layers@one_epoch"], 70.0, 90.0)
    _set_interval(results.cells["ycbv"]["output_layers@no_shuffle"], 60.0, 75.0)
    claim = _claim(results, "6")
    assert claim.checks[1].status == FAILS and "within the test-set sampling error" in claim.checks[1].numbers
    assert claim.checks[0].status == HOLDS and claim.checks[2].status == HOLDS


@pytest.mark.parametrize("check", [
    "{kind: within, left: {cell: a, value: mAP50_segm}, right: {cell: b, value: mAP50_segm}, interval: disjoint}",
    "{kind: compare, left: {cell: a, value: mAP50_segm}, right: {cell: b, value: mAP50_segm}, interval: overlap}",
    "{kind: compare, left: {cell: a, value: train_time_s}, right: {cell: b, value: train_time_s}, interval: disjoint}",
])
def test_interval_key_only_on_ordering_checks_of_maps(tmp_path, check):
    with pytest.raises(ValueError, match="interval must be one of \\['disjoint'\\], on a compare, highest or stream"):
        load_claims_spec(_spec_file(tmp_path, check))
