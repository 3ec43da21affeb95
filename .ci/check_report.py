"""Fail unless a finished run published everything the paper's report holds.

    python .ci/check_report.py [CONFIG]      # default workflow/config/default.yaml (the tiny report)

Checks paper_figures/{run}/: report.md and report.html, claims.csv with a decided status for every
claim of every dataset, the figures of every dataset (trade-off, precision / recall, per-class AP,
Train Time by phase: PNG, PDF and data CSV, each shown in report.md), the pre-training curve where
the DAG pre-trains the network, the tables (each with at least
one data row, and its LaTeX in booktabs style; the robot setting's among them where their variants
ran), the timing CSVs; and results/{run}/: the tidy
tables, with every configuration the claims use measured on the configured number of trials.
Prints what is missing and exits 1.
"""

from __future__ import annotations

import csv
import sys
from collections import Counter
from pathlib import Path

import yaml

from fastsegm.plan import BASE_VARIANT, Plan

#: The claims decided on every run; claim 7 (incremental) too where the run has the incremental variant.
CLAIMS = ("1", "2", "3", "4", "5", "6")
#: What a LaTeX table of the report must hold (the paper's venue style, booktabs).
LATEX_RULES = (r"\toprule", r"\midrule", r"\bottomrule", r"\caption{")
DECIDED = ("holds", "does not hold", "partial")


def rows(path: Path) -> list[dict]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def problems(plan: Plan) -> list[str]:
    found = []
    figures, results = Path(plan.figures), Path(plan.root)
    # The figures of each dataset: figures/{kind}_{dataset}.png, .pdf and .csv.
    drawn = [figures / "figures" / f"{kind}_{d}.{ext}" for d in plan.targets for kind in plan.figure_kinds(d)
             for ext in ("png", "pdf", "csv")]
    sheets = [Path(plan.contact_sheet_file(d)) for d in plan.targets] if plan.config["contact_sheet"] else []
    # The images report.md shows besides the per-dataset figures: the contact sheets and, where the
    # DAG pre-trains the network, its learning curve (with its CSV).
    shown = sheets + ([figures / "figures" / "pretrain_curve.png"] if plan.pretrain_curve else [])
    curve = [Path(plan.pretrain_curve)] if plan.pretrain_curve else []
    for path in [figures / "report.md", figures / "report.html", figures / "claims.csv", *drawn, *shown, *curve,
                 results / "results.csv", results / "timings.csv", results / "per_class.csv"]:
        if not path.is_file() or path.stat().st_size == 0:
            found.append(f"{path}: missing or empty")
    if (figures / "report.md").is_file():
        text = (figures / "report.md").read_text(encoding="utf-8")
        found += [f"{figures / 'report.md'}: does not show figures/{kind}_{d}.png" for d in plan.targets
                  for kind in plan.figure_kinds(d) if f"(figures/{kind}_{d}.png)" not in text]
        found += [f"{figures / 'report.md'}: does not show {image.name}" for image in shown
                  if f"(figures/{image.name})" not in text]
    for table in sorted((figures / "tables").glob("*.csv")):
        tex = table.with_suffix(".tex")
        if not tex.is_file():
            found.append(f"{tex}: missing (every table is also written as LaTeX)")
            continue
        latex = tex.read_text(encoding="utf-8")
        lacking = [rule for rule in LATEX_RULES if rule not in latex]
        if lacking:
            found.append(f"{tex}: lacks {', '.join(lacking)} (booktabs, caption above)")
        elif latex.index(r"\caption{") > latex.index(r"\begin{tabular}"):
            found.append(f"{tex}: the caption is under the table (IEEE T-RO puts it above)")
    # The robot setting's tables: false positives where the incremental variant ran, the depth
    # table where the depth-mask variant did; the stream table of every dataset.
    robot = [f"false_positives_{d}" for d in plan.incremental_targets()]
    robot += [f"depth_masks_{d}" for d in plan.depth_targets()] + [f"stream_{d}" for d in plan.targets]
    found += [f"{figures / 'tables' / name}.csv: missing" for name in robot
              if not (figures / "tables" / f"{name}.csv").is_file()]
    for folder, least in (("tables", 4 * len(plan.targets)), ("timings", 2)):
        tables = sorted((figures / folder).glob("*.csv"))
        if len(tables) < least:
            found.append(f"{figures / folder}: {len(tables)} CSV tables, expected at least {least}")
        found += [f"{t}: no data row" for t in tables if not rows(t)]
    if (figures / "claims.csv").is_file():
        status = {(r["dataset"], r["claim"]): r["status"] for r in rows(figures / "claims.csv")}
        for dataset in plan.targets:
            for claim in CLAIMS + (("7",) if dataset in plan.incremental_targets() else ()):
                if status.get((dataset, claim)) not in DECIDED:
                    found.append(f"claim {claim} on {dataset}: {status.get((dataset, claim), 'absent')!r}, not decided")
    if (results / "results.csv").is_file():
        trials = Counter()
        for row in rows(results / "results.csv"):
            if row["variant"] in ("", "no_shuffle", "one_epoch") and not row["budget_s"]:
                trials[(row["dataset"], row["method"], row["variant"], row["n_B"])] += 1
        for dataset in plan.targets:
            for method in plan.methods:
                n_B = str(plan.benchmark_n_B(dataset, method)) if plan.kind(method) == "protocol" else ""
                want = plan.trials_of(BASE_VARIANT, method)
                if trials[(dataset, method, "", n_B)] != want:
                    found.append(f"{dataset} {method}: {trials[(dataset, method, '', n_B)]} trials in "
                                 f"results.csv, expected {want}")
    return found


def main(argv: list[str]) -> int:
    config = argv[1] if len(argv) > 1 else "workflow/config/default.yaml"
    plan = Plan(yaml.safe_load(Path(config).read_text()))
    found = problems(plan)
    for line in found:
        print(f"check_report: {line}", file=sys.stderr)
    if not found:
        print(f"check_report: {plan.figures} is complete")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
