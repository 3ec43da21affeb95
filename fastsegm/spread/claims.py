"""Each claim's verdict under each pre-training seed: the claims.csv of every seed's report ->
spread_claims.csv and a table in spread.md. Torch-free.

A claim is *stable* across seeds when every seed's report gives it the same status on that
dataset, and *unstable* when the seeds decide it differently (it holds under one pre-trained
network and not under another). When the statuses differ but some seed could not decide the claim
(*partial*, *not run*, or no row at all: "—", e.g. its run lacks the ablation the claim needs),
stability is unknown (None): absence is no evidence either way.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from pathlib import Path
from typing import Sequence

from fastsegm.atomic import write_text

#: What spread_claims.csv needs of a report's claims.csv (`fastsegm report`; it has more columns).
NEEDED = ("dataset", "claim", "status")
MISSING = "—"
#: The statuses that decide a claim (docs/claims.md); the others say what could not be checked.
DECIDED = ("holds", "does not hold")


@dataclasses.dataclass(frozen=True)
class ClaimSpread:
    """One claim on one dataset: its status under each seed, in the seeds' order."""

    dataset: str
    claim: str
    statuses: dict[int, str]

    @property
    def stable(self) -> bool | None:
        """True: the same status under every seed; False: decided differently; None: unknown."""
        statuses = set(self.statuses.values())
        if len(statuses) == 1:
            return True
        return False if statuses <= set(DECIDED) else None


def read_claim_statuses(path: str | os.PathLike) -> dict[tuple[str, str], str]:
    """(dataset, claim) -> status of a report's claims.csv (one row per check; the claim's status
    repeats on each). Raises FileNotFoundError, or ValueError naming the file for a missing column,
    an empty status or two statuses of one claim."""
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        missing = [c for c in NEEDED if c not in (reader.fieldnames or ())]
        if missing:
            raise ValueError(f"{path}: not a report's claims.csv: no column {', '.join(missing)}")
        statuses: dict[tuple[str, str], str] = {}
        for line, row in enumerate(reader, start=2):
            key, status = (row["dataset"], row["claim"]), row["status"].strip()
            if not status:
                raise ValueError(f"{path}, line {line}: claim {key[1]} on {key[0]} has no status")
            if statuses.setdefault(key, status) != status:
                raise ValueError(f"{path}, line {line}: claim {key[1]} on {key[0]} is {status!r} here and "
                                 f"{statuses[key]!r} on an earlier line")
    return statuses


def claim_spreads(claims: Sequence[str | os.PathLike], seeds: Sequence[int]) -> list[ClaimSpread]:
    """Every (dataset, claim) of any seed's claims.csv, sorted by dataset then claim number.
    Raises ValueError when the files and seeds differ in number (the readers' errors otherwise)."""
    if len(claims) != len(seeds):
        raise ValueError(f"{len(claims)} claims file(s) for {len(seeds)} pre-training seed(s) {list(seeds)}: "
                         "give one claims.csv per seed, in --pretrain-seeds order")
    by_seed = {int(seed): read_claim_statuses(path) for path, seed in zip(claims, seeds)}
    keys = sorted({key for statuses in by_seed.values() for key in statuses},
                  key=lambda key: (key[0], int(key[1]) if key[1].isdigit() else key[1]))
    return [ClaimSpread(dataset, claim, {seed: statuses.get((dataset, claim), MISSING)
                                         for seed, statuses in by_seed.items()})
            for dataset, claim in keys]


_SAME = {True: "yes", False: "no", None: "unknown"}


def _columns(seeds: Sequence[int]) -> list[str]:
    return ["dataset", "claim", *[f"seed_{s}" for s in seeds], "stable"]


def claims_csv_text(spreads: Sequence[ClaimSpread], seeds: Sequence[int]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(_columns(seeds))
    for spread in spreads:
        writer.writerow([spread.dataset, spread.claim, *[spread.statuses[int(s)] for s in seeds],
                         "" if spread.stable is None else str(spread.stable).lower()])
    return buffer.getvalue()


def claims_md_lines(spreads: Sequence[ClaimSpread], seeds: Sequence[int]) -> list[str]:
    """spread.md's section on the claims: a row per dataset and claim, a column per seed."""
    unstable = [f"{s.claim} ({s.dataset})" for s in spreads if s.stable is False]
    unknown = [f"{s.claim} ({s.dataset})" for s in spreads if s.stable is None]
    lines = ["## Claims across pre-training seeds", "",
             "Each seed's report decides the claims on its own run (docs/claims.md); *same for all* says "
             "whether every seed gives the claim the same status (*unknown* where they differ but a seed "
             "could not decide it). "
             + (f"Decided differently by the seeds: claims {', '.join(unstable)}." if unstable
                else "No claim is decided differently by the seeds.")
             + (f" Not decided by every seed: claims {', '.join(unknown)}." if unknown else ""), "",
             "| Dataset | Claim | " + " | ".join(f"seed {s}" for s in seeds) + " | Same for all |",
             "| --- | --- | " + " | ".join("---" for _ in seeds) + " | --- |"]
    for spread in spreads:
        lines.append(f"| {spread.dataset} | {spread.claim} | "
                     + " | ".join(spread.statuses[int(s)] for s in seeds)
                     + f" | {_SAME[spread.stable]} |")
    return lines + [""]


def write_claims_csv(spreads: Sequence[ClaimSpread], seeds: Sequence[int], out_csv: str | os.PathLike) -> None:
    write_text(out_csv, claims_csv_text(spreads, seeds))
