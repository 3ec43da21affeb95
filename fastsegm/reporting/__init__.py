"""From tidy result tables to the paper's tables, trade-off figures, timings, claims and report.md.

Reads only tidy files, never models. Data flow: `tidy.tabulate` (metrics JSON + timing CSVs ->
results.csv, per_class.csv, timings.csv; `fastsegm tabulate`) -> `tidy.load_tables` (or, for older
runs, `collect.collect` over a results folder) -> `runs` (one record per scored model, joined with
its timing rows: the one join rule) -> `cells` (mean +- std over trials, the configurations each
table and claim uses) -> `tables` / `figures` / `timings` / `claims` -> `report` (report.md).
Labels, order, colours and the paper method each method plays come from the methods file
(`methods`); the paper's numbers live in `published.yaml`, the claims' checks in `claims.yaml`.
"""
