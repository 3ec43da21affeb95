"""fastsegm.spread.claims: each claim's verdict under each pre-training seed, from hand-written
claims.csv files (a report writes one row per check, the claim's status on each)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from fastsegm.cli import main
from fastsegm.spread.claims import MISSING, ClaimSpread, claim_spreads, read_claim_statuses

from .test_spread_compute import _seed_files

HEADER = ["dataset", "claim", "status", "trials", "check", "check_status", "check_trials", "numbers"]


def _claims(path: Path, statuses: dict[tuple[str, str], str], checks: int = 2) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(HEADER)
        for (dataset, claim), status in statuses.items():
            for check in range(checks):
                writer.writerow([dataset, claim, status, 3, f"check {check}", status, 3, "numbers, with a comma"])
    return path


def _three_seeds(tmp_path: Path) -> list[Path]:
    # Claim 1 holds under every seed; claim 3 flips under seed 1; claim 10 sorts after claim 3;
    # seed 2's run decides nothing on synth_ho3d.
    base = {("synth_ycbv", "1"): "holds", ("synth_ycbv", "3"): "does not hold", ("synth_ycbv", "10"): "not run",
            ("synth_ho3d", "1"): "holds"}
    flipped = {**base, ("synth_ycbv", "3"): "holds"}
    only_ycbv = {k: v for k, v in base.items() if k[0] == "synth_ycbv"}
    return [_claims(tmp_path / f"p{s}" / "claims.csv", statuses)
            for s, statuses in enumerate((base, flipped, only_ycbv))]


def test_a_claim_is_stable_when_every_seed_gives_it_the_same_status(tmp_path):
    spreads = claim_spreads(_three_seeds(tmp_path), [0, 1, 2])
    assert [(s.dataset, s.claim) for s in spreads] == [("synth_ho3d", "1"), ("synth_ycbv", "1"),
                                                       ("synth_ycbv", "3"), ("synth_ycbv", "10")]
    by_key = {(s.dataset, s.claim): s for s in spreads}
    # The same status everywhere, "not run" too, is stable.
    assert by_key["synth_ycbv", "1"].stable is True and by_key["synth_ycbv", "10"].stable is True
    assert by_key["synth_ycbv", "3"].stable is False
    assert by_key["synth_ycbv", "3"].statuses == {0: "does not hold", 1: "holds", 2: "does not hold"}
    # Undecided under one seed: unknown, neither stable nor unstable by absence.
    assert by_key["synth_ho3d", "1"].statuses == {0: "holds", 1: "holds", 2: MISSING}
    assert by_key["synth_ho3d", "1"].stable is None
    partial = ClaimSpread("synth_ycbv", "5", {0: "holds", 1: "partial"})
    assert partial.stable is None


def test_bad_claims_files_are_named(tmp_path):
    files = _three_seeds(tmp_path)
    with pytest.raises(ValueError, match="3 claims file.*2 pre-training seed"):
        claim_spreads(files, [0, 1])
    no_status = tmp_path / "no_status.csv"
    no_status.write_text("dataset,claim\nsynth_ycbv,1\n")
    with pytest.raises(ValueError, match=r"no_status\.csv: not a report's claims\.csv: no column status"):
        read_claim_statuses(no_status)
    empty = tmp_path / "empty.csv"
    empty.write_text("dataset,claim,status\nsynth_ycbv,1, \n")
    with pytest.raises(ValueError, match=r"empty\.csv, line 2: claim 1 on synth_ycbv has no status"):
        read_claim_statuses(empty)
    two = tmp_path / "two.csv"
    two.write_text("dataset,claim,status\nsynth_ycbv,1,holds\nsynth_ycbv,1,partial\n")
    with pytest.raises(ValueError, match=r"two\.csv, line 3: claim 1 on synth_ycbv is 'partial' here and 'holds'"):
        read_claim_statuses(two)
    with pytest.raises(FileNotFoundError):
        read_claim_statuses(tmp_path / "missing.csv")


def test_the_command_writes_the_claims_beside_the_spread(tmp_path, capsys):
    results = [str(f) for f in _seed_files(tmp_path)]
    claims = [str(f) for f in _three_seeds(tmp_path)]
    out = {name: tmp_path / name for name in ("spread.csv", "spread.md", "spread_claims.csv")}
    assert main(["spread", "--results", *results, "--pretrain-seeds", "0", "1", "2",
                 "--out-csv", str(out["spread.csv"]), "--out-md", str(out["spread.md"]),
                 "--claims", *claims, "--out-claims-csv", str(out["spread_claims.csv"])]) == 0
    assert "1 of 4 claims decided differently by the seeds, 1 not decided by every seed" in capsys.readouterr().out
    rows = list(csv.DictReader(out["spread_claims.csv"].open()))
    assert list(rows[0]) == ["dataset", "claim", "seed_0", "seed_1", "seed_2", "stable"]
    assert rows[0]["stable"] == "" and rows[1]["stable"] == "true"
    assert rows[2] == {"dataset": "synth_ycbv", "claim": "3", "seed_0": "does not hold", "seed_1": "holds",
                       "seed_2": "does not hold", "stable": "false"}
    md = out["spread.md"].read_text()
    assert "## Claims across pre-training seeds" in md
    assert "Decided differently by the seeds: claims 3 (synth_ycbv). Not decided by every seed: claims 1 (synth_ho3d)." in md
    assert "| synth_ho3d | 1 | holds | holds | — | unknown |" in md
    assert "| synth_ycbv | 3 | does not hold | holds | does not hold | no |" in md


def test_claims_and_their_output_go_together(tmp_path, capsys):
    results = [str(f) for f in _seed_files(tmp_path, seeds=(0,))]
    assert main(["spread", "--results", *results, "--pretrain-seeds", "0", "--out-csv", str(tmp_path / "s.csv"),
                 "--out-md", str(tmp_path / "s.md"), "--claims", str(tmp_path / "c.csv")]) == 2
    assert "give --claims and --out-claims-csv together" in capsys.readouterr().err
    assert not (tmp_path / "s.csv").exists()
