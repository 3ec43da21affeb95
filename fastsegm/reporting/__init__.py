"""From tidy result files to the paper's tables, trade-off figures, timings, claims and report.md.

Reads only metrics JSON files, timing CSVs and provenance JSON files under a results folder (never
models). Data flow: `collect` (find and load files) -> `runs` (one record per metrics file, joined
with its timing rows) -> `cells` (mean +- std over trials, the configurations each table and claim
uses) -> `tables` / `figures` / `timings` / `claims` -> `report` (report.md). The paper's numbers
live in `published.yaml`, the claims' comparators and tolerances in `claims.yaml`.
"""
