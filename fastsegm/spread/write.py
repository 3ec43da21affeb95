"""spread.csv (every row of `compute.spread_of`) and spread.md (one table per dataset). Torch-free."""

from __future__ import annotations

import csv
import io
import os
from typing import Any, Sequence

from fastsegm.atomic import write_text
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.spread.claims import ClaimSpread, claims_md_lines
from fastsegm.spread.compute import SPREAD_COLUMNS, Spread, is_missing, std_interval_factors

#: Decimals of the mAPs (percent) in both files: far below any spread worth reading.
DIGITS = 4


def _cell(value: Any) -> Any:
    if is_missing(value):
        return ""
    if isinstance(value, float):
        return round(value, DIGITS)
    return value


def spread_csv_text(spreads: Sequence[Spread]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(SPREAD_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for spread in spreads:
        writer.writerow({k: _cell(v) for k, v in spread.row().items()})
    return buffer.getvalue()


def _number(value: float | None) -> str:
    return "—" if is_missing(value) else f"{value:.2f}"


def spread_md_text(spreads: Sequence[Spread], seeds: Sequence[int], sources: Sequence[str],
                   claims: Sequence[ClaimSpread] = ()) -> str:
    """A table per dataset: a row per configuration, a cell per mAP `mean ± seeds (trials)`; then,
    given the seeds' claim verdicts, the claims table (`fastsegm.spread.claims`). The tables show
    the configurations every seed measured; spread.csv has the others too (a run's own seed is the
    whole run, the other seeds only the spread's methods and variants)."""
    partial = {tuple(s.config.values()) for s in spreads if s.n_seeds < len(seeds)}
    spreads = [s for s in spreads if s.n_seeds == len(seeds)]
    lines = [f"# Spread across pre-training seeds {', '.join(str(s) for s in seeds)}", "",
             "Each cell: mean over seeds of the seed's trial mean ± the sample std of those means across "
             "pre-training seeds (in brackets: the mean within-seed sample std across trials); — where "
             "there is one seed / one trial. Seeds × trials in the last column. From "
             + ", ".join(f"`{s}`" for s in sources) + "; every statistic, with min and max, in spread.csv "
             "(docs/workflow.md, section \"Spread across pre-training seeds\")"
             + (f", with {len(partial)} more configuration{'' if len(partial) == 1 else 's'} that only some "
                "seeds measured" if partial else "")
             + ".", ""]
    if len(seeds) > 1:
        low, high = std_interval_factors(len(seeds))
        lines += [f"How far {len(seeds)} seeds pin a spread down: a std s across {len(seeds)} seeds puts the "
                  f"std of the seed's effect in [{low:.2f} s, {high:.2f} s] (95 % confidence, chi-square; "
                  "spread.csv's `std_across_seeds_low95` / `_high95`).", ""]
    rows: dict[str, dict[tuple, dict[str, Spread]]] = {}
    for spread in spreads:
        key = tuple(spread.config[k] for k in ("method", "head", "variant", "model"))
        rows.setdefault(spread.config["dataset"], {}).setdefault(key, {})[spread.metric] = spread
    for dataset, configs in rows.items():
        lines += [f"## {dataset}", "", "| Method | Variant | Model | " + " | ".join(METRIC_KEYS) + " | Seeds × trials |",
                  "| --- | --- | --- | " + " | ".join("---:" for _ in METRIC_KEYS) + " | --- |"]
        for (method, head, variant, model), cells in configs.items():
            name = method if head in (None, "", "falkon") else f"{method} ({head})"
            shown = [f"{_number(s.mean)} ± {_number(s.std_across_seeds)} ({_number(s.mean_std_within_seed)})"
                     if (s := cells.get(m)) else "" for m in METRIC_KEYS]
            counts = sorted({len(v) for v in next(iter(cells.values())).by_seed.values()})
            trials = str(counts[0]) if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
            lines.append(f"| {name} | {variant or 'base'} | {model} | " + " | ".join(shown)
                         + f" | {len(next(iter(cells.values())).by_seed)} × {trials} |")
        lines.append("")
    if claims:
        lines += claims_md_lines(claims, seeds)
    return "\n".join(lines)


def write_spread(spreads: Sequence[Spread], seeds: Sequence[int], sources: Sequence[str],
                 out_csv: str | os.PathLike, out_md: str | os.PathLike,
                 claims: Sequence[ClaimSpread] = ()) -> None:
    """Both files, each written atomically (a half-written table never looks done to Snakemake)."""
    write_text(out_csv, spread_csv_text(spreads))
    write_text(out_md, spread_md_text(spreads, seeds, [str(s) for s in sources], claims))
