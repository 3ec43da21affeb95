"""`fastsegm report`: the tidy tables of a run -> paper_figures/{run}/{tables,figures,timings}/ and report.md.

`build_report` computes everything from what it is given (`Collected`: the rows of results.csv and
timings.csv, via `tidy.load_tables`, or the files of a results folder, via `collect.collect`) and
the methods file, and writes it (atomic writes); `render_report` only turns the computed pieces
into the Markdown text.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
from pathlib import Path
from typing import Any, Mapping

import yaml

from fastsegm.atomic import write_text
from fastsegm.reporting.cells import ResultSet, build_results, expected_trials, role_view
from fastsegm.reporting.claims import ClaimResult, evaluate_claims, load_claims_spec
from fastsegm.reporting.collect import Collected
from fastsegm.reporting.heads import heads_figure_records, heads_table, plot_heads
from fastsegm.reporting.methods import PAPER_HEAD, MethodTable
from fastsegm.reporting.pretrain_figure import pretrain_section
from fastsegm.reporting.published import load_published, paper_dataset, paper_label, published_results
from fastsegm.reporting.render import Table, to_csv, to_markdown, write_table
from fastsegm.reporting.robot_tables import read_depth_summaries, read_false_positives, robot_tables
from fastsegm.reporting.report_figures import FigureInputs, figures_section, write_figures
from fastsegm.reporting.runs import Run, join_runs
from fastsegm.reporting.scoring import conventions_text
from fastsegm.reporting.tables import paper_tables, stream_table
from fastsegm.reporting.timings import after_acquisition_table, extraction_fps_table, phase_table
from fastsegm.timing import LOADED_CPU_FRACTION
from fastsegm.reporting.incremental_figure import read_incremental
from fastsegm.reporting.tuning import tuning_tables


@dataclasses.dataclass
class Report:
    """What `build_report` computed and where it wrote it (paths relative to `out_dir`)."""

    out_dir: Path
    run: str | None
    collected: Collected
    methods: MethodTable
    measured: ResultSet
    published: dict[str, Any]
    claims: list[ClaimResult]
    paper_claims: list[ClaimResult]
    tables: list[Table]
    tuning_tables: list[Table]
    timing_tables: list[Table]
    figures: dict[str, dict[str, list[str]]]   # dataset -> kind -> [png, pdf, csv]
    files: list[str]
    heads_table: Table | None = None     # the heads side by side (fastsegm.reporting.heads)
    heads_figure: list[str] = dataclasses.field(default_factory=list)  # png, pdf, data csv
    contact_sheets: list[str] = dataclasses.field(default_factory=list)  # PNGs, relative to out_dir
    pretraining: list[str] = dataclasses.field(default_factory=list)  # report.md's pre-training section


def _stream_n_B(spec: Mapping[str, Any]) -> int:
    for claim in spec["claims"]:
        for check in claim["checks"]:
            if check["kind"] == "stream":
                return int(check["n_B"])
    return 2


def benchmark_n_B(runs: list[Run], methods: MethodTable,
                  published: Mapping[str, Any]) -> dict[str, dict[str, tuple[int, str]]]:
    """dataset -> method -> (n_B of its benchmark cell, where that comes from), for every method run.

    The methods file's benchmark_n_B for the dataset first, else the paper's n_B of the method's
    role on the dataset's real counterpart; methods with neither get none (the sweep's largest).
    """
    prefs: dict[str, dict[str, tuple[int, str]]] = {}
    for dataset in sorted({r.meta["dataset"] for r in runs}):
        paper_n_B = published.get("n_B", {}).get(paper_dataset(published, dataset) or "", {})
        prefs[dataset] = {}
        for method in sorted({r.meta["method"] for r in runs if r.meta["dataset"] == dataset}):
            entry, role = methods.get(method), methods.role_of(method)
            if entry is not None and dataset in entry.benchmark_n_B:
                prefs[dataset][method] = (entry.benchmark_n_B[dataset], "the methods file's benchmark_n_B")
            elif role in paper_n_B:
                prefs[dataset][method] = (int(paper_n_B[role]), "the paper's setting")
    return prefs


def build_report(collected: Collected, out_dir: str | os.PathLike, methods: MethodTable,
                 run: str | None = None, trials: int | None = None,
                 claims_path: str | os.PathLike | None = None,
                 published_path: str | os.PathLike | None = None,
                 tuning: list[str | os.PathLike] | tuple = (),
                 incremental: list[str | os.PathLike] | tuple = (),
                 contact_sheets: list[str | os.PathLike] | tuple = (),
                 false_positives: list[str | os.PathLike] | tuple = (),
                 depth_masks: list[str | os.PathLike] | tuple = (),
                 pretrain_curve: str | os.PathLike | None = None) -> Report:
    """Compute the report of `collected` and write it under `out_dir`.

    methods: the methods file (labels, order, colours, roles, benchmark n_B, trials). run: the run's
    name for the title (default: the runs in the rows). trials: the expected trial count (default:
    the methods file's, else the provenance's, else the most seen). tuning: the tune.csv files of
    the run's tuned methods (their grids become tables). incremental: the incremental.csv files of
    the run's incremental variants (their curves become a figure). contact_sheets: PNGs of test
    predictions (`fastsegm contact-sheet`) inside `out_dir`, shown as they are. false_positives: the
    false_positives.csv of the incremental runs; depth_masks: the depth_masks.json of the depth-mask
    datasets (the robot setting's tables). pretrain_curve: the run's pretrain_curve.csv (the
    pre-training section and figure; None: an imported network). Raises ValueError on bad input.
    """
    out = Path(out_dir)
    runs = join_runs(collected.metrics, collected.timings)
    published = load_published(published_path)
    spec = load_claims_spec(claims_path)
    if trials is None and methods.trials is not None:
        n_expected, source = methods.trials, f"the methods file `{methods.where}`"
    else:
        n_expected, source = expected_trials(collected.provenance, runs, trials)
    datasets = sorted({r.meta["dataset"] for r in runs})
    measured = build_results(runs, n_expected, source, benchmark_n_B(runs, methods, published),
                             methods.variant_trials, {m.name: m.trials for m in methods.methods if m.trials})
    paper = published_results(published)

    files: list[str] = []
    tables = paper_tables(measured, paper, published, methods)
    tables += [stream_table(d, measured, paper, published, methods, n_B=_stream_n_B(spec)) for d in datasets]
    robot = robot_tables(datasets, measured, methods, read_false_positives(false_positives),
                         read_depth_summaries(depth_masks))
    tables += robot
    tuned = tuning_tables(tuning, methods)
    for table in tables + tuned:
        files += [str(p.relative_to(out)) for p in write_table(table, out / "tables").values()]
    timing_tables = [phase_table(runs, n_expected, methods),
                     extraction_fps_table(collected.timings, published, methods),
                     after_acquisition_table(runs, n_expected, methods)]
    for table in timing_tables:
        write_text(out / "timings" / f"{table.name}.csv", to_csv(table))
        files.append(f"timings/{table.name}.csv")

    steps = read_incremental(incremental)
    figures = write_figures(FigureInputs(collected, runs, measured, paper, published, methods, steps), datasets, out)
    files += [path for kinds in figures.values() for paths in kinds.values() for path in paths]

    heads, heads_figure = _heads_outputs(measured, runs, methods, out)
    if heads is not None:
        files += [str(p.relative_to(out)) for p in write_table(heads, out / "tables").values()] + heads_figure

    claims = evaluate_claims(role_view(measured, methods.role_cell, methods.sort_key), spec, datasets)
    paper_claims = evaluate_claims(paper, spec)
    claim_rows = [{"dataset": c.dataset, "claim": c.claim, "status": c.status, "trials": c.n,
                   "check": k.description, "check_status": k.status, "check_trials": k.n, "numbers": k.numbers}
                  for c in claims for k in c.checks]
    write_text(out / "claims.csv", to_csv(Table("claims", "", [], [], claim_rows)))
    files.append("claims.csv")
    sheets = [_inside(out, sheet) for sheet in contact_sheets]
    pretraining, curve_files = pretrain_section(pretrain_curve, out / "figures", out)
    files += curve_files
    report = Report(out, run, collected, methods, measured, published, claims, paper_claims, tables,
                    tuned, timing_tables, figures, files, heads, heads_figure, sheets, pretraining)
    write_text(out / "report.md", render_report(report, spec))
    return report


def _inside(out: Path, image: str | os.PathLike) -> str:
    """`image` relative to the report's folder (report.md links it). Raises FileNotFoundError /
    ValueError naming the file when it is missing or elsewhere."""
    path = Path(image)
    if not path.is_file():
        raise FileNotFoundError(f"contact sheet {path} does not exist")
    try:
        return path.resolve().relative_to(out.resolve()).as_posix()
    except ValueError:
        raise ValueError(f"contact sheet {path} is not inside the report's folder {out}") from None


def _contact_sheets_section(report: Report) -> list[str]:
    if not report.contact_sheets:
        return []
    lines = ["## Test predictions", "",
             "Each method's best detections on test images, drawn side by side (`fastsegm contact-sheet`: one "
             "row per image, one column per method, its first trial at its benchmark configuration).", ""]
    for sheet in report.contact_sheets:
        lines += [f"![test predictions]({sheet})", "", f"File: [PNG]({sheet})", ""]
    return lines


def _heads_outputs(measured: ResultSet, runs: list[Run], methods: MethodTable,
                   out: Path) -> tuple[Table | None, list[str]]:
    """The heads table and its figure (png, pdf, data csv relative to `out`; none without points)."""
    table = heads_table(measured, runs, methods)
    if table is None:
        return None, []
    records = heads_figure_records(measured, methods)
    stem = out / "figures" / "heads"
    if not any(r["train_time_s_mean"] is not None and r["mAP50_segm_mean"] is not None for r in records):
        return table, []
    write_text(stem.with_suffix(".csv"), to_csv(Table(stem.name, "", list(records[0]), [], records)))
    paths = plot_heads(records, stem)
    return table, [str(p.relative_to(out)) for p in paths] + [str(stem.with_suffix(".csv").relative_to(out))]


def _claims_section(report: Report, spec: Mapping[str, Any]) -> list[str]:
    paper_status = {(c.dataset, c.claim): c.verdict for c in report.paper_claims}
    tol = spec["tolerance"]
    lines = ["## Claims", "",
             f"The paper's claims (docs/claims.md), decided from this run's numbers with the checks of "
             f"`{spec['where']}`, "
             f"each on the methods that play the paper's ones (protocols with the {PAPER_HEAD} head, the baselines); "
             f"tol = max({tol['floor']:g} point, the {'larger std of the two methods' if tol['std'] == 'larger' else 'floor only'}); "
             "mAPs are compared by their mean over trials, times by their median. A row that stands in for a "
             "configuration that was not run (the largest n_B or budget in the benchmark row) decides no claim: its "
             "checks are *not run*. *partial*: what could be checked holds, but a comparator (or a check) has no "
             "data, so the claim is not established. *n = 1*: the verdict rests on a single trial, whose spread is "
             "unknown (std 0, so tol is the floor alone). "
             "A check that one method's mAP is higher (or lower) than another's also needs their bootstrap 95 % "
             "intervals over the test set to be disjoint, where the files carry intervals (docs/evaluation.md); "
             "the numbers say which way each was decided. "
             "The last column gives the verdict of the same checks on the paper's numbers of the real counterpart. "
             "Whether a verdict survives another pre-trained network is what `snakemake --cores 2 spread` asks "
             "(spread_claims.csv); docs/claims.md#at-the-tiny-scale-across-pre-trained-networks has the tiny "
             "scale's answer: which verdicts change with the network, and why the stable ones fail there.", ""]
    for claim in spec["claims"]:
        lines.append(f"- **Claim {claim['id']}.** {claim['text']}")
    for dataset in sorted({c.dataset for c in report.claims}):
        real = paper_dataset(report.published, dataset)
        rows = []
        for c in (c for c in report.claims if c.dataset == dataset):
            rows.append([c.claim, c.verdict, c.numbers, paper_status.get((real, c.claim), "—")])
        table = Table(f"claims_{dataset}", "", ["Claim", "Status", "Deciding numbers", "On the paper's numbers"],
                      rows, [])
        lines += ["", f"### {dataset}" + (f" (paper counterpart: {real})" if real and real != dataset else ""), "",
                  to_markdown(table).rstrip()]
    return lines


def _provenance_section(collected: Collected) -> list[str]:
    lines = ["## Provenance", ""]
    records = collected.provenance
    if not records:
        return lines + [f"No provenance record with {collected.source} (`fastsegm report --provenance FILE`)."]
    primary = min(records, key=lambda r: (len(Path(r["path"]).parts), r["path"]))
    revisions = sorted({str(r.get("git_revision")) for r in records})
    devices = sorted({str(r.get("device")) for r in records})
    dates = sorted(str(r.get("date")) for r in records if r.get("date"))
    lines += [f"- provenance files: {len(records)} (shown: `{primary['path']}`)",
              f"- git revision: {', '.join(f'`{r}`' for r in revisions)}",
              f"- device: {'; '.join(devices)}",
              f"- host: {', '.join(sorted({str(r.get('host')) for r in records}))}",
              f"- date: {dates[0] + ' to ' + dates[-1] if dates else '—'}"]
    versions = primary.get("versions") or {}
    if versions:
        lines += ["", "| library | version |", "|---|---|"]
        lines += [f"| {k} | {v if v is not None else '—'} |" for k, v in versions.items()]
    config = primary.get("config")
    lines += ["", "Resolved config:", "", "```yaml",
              yaml.safe_dump(config, sort_keys=False).rstrip() if config else "(none recorded)", "```"]
    return lines


def render_report(report: Report, spec: Mapping[str, Any]) -> str:
    """The Markdown of report.md: summary, inputs, tables, figures, timings, claims, provenance."""
    m = report.measured
    datasets = sorted(m.cells)
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    lines = [f"# fastsegm report: run {report.run or ', '.join(sorted({str(x['meta']['run']) for x in report.collected.metrics}))}",
             "", f"Generated by `fastsegm report` at {now} from {report.collected.source}: "
             f"{len(report.collected.metrics)} scored models, {len(report.collected.timings)} timing rows, "
             f"{len(report.collected.provenance)} provenance records. Every number below is read from those files.", ""]
    lines += ["## Summary of the claims", ""]
    ids = [c["id"] for c in spec["claims"]]
    summary = [[d] + [next(c.verdict for c in report.claims if c.dataset == d and c.claim == i) for i in ids]
               for d in datasets]
    lines += [to_markdown(Table("summary", "", ["Dataset"] + [f"Claim {i}" for i in ids], summary, [])).rstrip(), ""]

    lines += ["## Inputs", "",
              "- datasets: " + ", ".join(f"{d} (compared with the paper's numbers on {paper_label(report.published, d)})"
                                for d in datasets),
              f"- expected trials per configuration: {m.n_expected} ({m.trials_source})",
              f"- methods (from `{report.methods.where}`, in table order; a method plays the paper's method "
              f"of its protocol when its head is {PAPER_HEAD}, of its baseline always, and only those decide claims):", ""]
    lines += [to_markdown(_methods_table(report)).rstrip(), ""]
    flagged = [(d, c) for d in datasets for c in m.cells[d].values() if c.missing_trials]
    flagged += [(d, p) for d in datasets for pts in m.curves.get(d, {}).values() for p in pts if p.missing_trials]
    if flagged:
        lines.append("- **missing trials** (means and stds are over the trials present):")
        lines += [f"  - {d} {c.name} {_point(c)}: {c.trials_label()}" for d, c in flagged]
    else:
        lines.append("- missing trials: none")
    lines += ["- how the report reads the files: a timing row joins a scored model on run, dataset, method, "
              "variant, trial, and on head / seed / n_B / budget_s / shuffle where the row sets them (an empty field "
              "is a phase shared by the trial's runs, e.g. one extraction for the whole n_B sweep). The benchmark "
              "configuration of a method is its run without a time budget; in an n_B sweep, the methods file's "
              "`benchmark_n_B` for the dataset, else the paper's n_B when it was run, else the largest.",
              "- std: population std (ddof = 0) over trials, in every table."]
    lines += conventions_text(report.collected.metrics) + [""]
    lines += report.pretraining

    lines += ["## Tables", "",
              "Each table is also written as LaTeX in the style of the paper's venue (IEEE T-RO: booktabs "
              "rules, caption above, mean ± std as $x \\pm y$; needs `\\usepackage{booktabs}`), ready to paste.", ""]
    for table in report.tables:
        lines += [to_markdown(table, heading=f"### {table.title}").rstrip(),
                  "", f"Files: [CSV](tables/{table.name}.csv), [Markdown](tables/{table.name}.md), "
                  f"[LaTeX](tables/{table.name}.tex)", ""]
    lines += _heads_section(report)
    lines += ["## Tuning", ""]
    if not report.tuning_tables:
        lines += ["No tuning in this run: every method trained with the sigma / lambda of its config.", ""]
    for table in report.tuning_tables:
        lines += [to_markdown(table, heading=f"### {table.title}").rstrip(), "",
                  f"Files: [CSV](tables/{table.name}.csv), [Markdown](tables/{table.name}.md), "
                  f"[LaTeX](tables/{table.name}.tex)", ""]
    lines += figures_section(report.figures, report.collected)
    lines += _contact_sheets_section(report)
    lines += ["## Timings", "", _timing_conditions(report), ""]
    for table in report.timing_tables:
        body = to_markdown(table, heading=f"### {table.title}").rstrip() if table.rows else \
            f"### {table.title}\n\nNo timing rows."
        lines += [body, "", f"File: [CSV](timings/{table.name}.csv)", ""]
    lines += _claims_section(report, spec) + [""]
    lines += _provenance_section(report.collected) + [""]
    return "\n".join(lines)


def _timing_conditions(report: Report) -> str:
    """The sentence on the machine's load: which phases ran loaded, from the phase table's flags."""
    records = next((t.records for t in report.timing_tables if t.name == "phases"), [])
    flagged = [r for r in records if r["loaded_trials"]]
    checked = sum(1 for r in records if r["checked_trials"])
    rule = (f"A phase is flagged *loaded* when the process ran on a CPU for under {LOADED_CPU_FRACTION:g} of its "
            f"wall time (CPU / (wall × threads) < {LOADED_CPU_FRACTION:g} / threads): CPU-bound work on an idle "
            "machine never does, so other jobs shared its cores and its time overstates what the method needs.")
    if not records:
        return rule
    if not checked:
        return rule + " No timing row here records its CPU time and threads (files written before they were), " \
                      "so no phase could be checked."
    if not flagged:
        return rule + f" None of the {checked} phases checked was loaded."
    names = ", ".join(" ".join(p for p in (r["dataset"], r["cell"], _point_of(r), r["phase"]) if p)
                      + f" ({r['loaded_trials']} of {r['checked_trials']} trials)" for r in flagged)
    return rule + f" **{len(flagged)} of {checked} phases checked ran loaded**: {names}; read their times, and " \
                  "the claims that rest on them, as upper bounds."


def _point_of(record: Mapping[str, Any]) -> str:
    if record.get("budget_s") is not None:
        return f"budget {record['budget_s']:g} s"
    return f"n_B = {record['n_B']}" if record.get("n_B") is not None else ""


def _methods_table(report: Report) -> Table:
    """Name, label, what it runs, head and the paper method it plays, of each method in the tables."""
    listed = [m.name for m in report.methods.methods]
    seen = sorted({str(x["meta"]["method"]) for x in report.collected.metrics} - set(listed))
    rows = []
    for name in listed + seen:
        entry = report.methods.get(name)
        runs = f"{entry.kind} {entry.target}" if entry else "— (not in the methods file)"
        head = (entry.head or (PAPER_HEAD if entry.kind == "protocol" else "—")) if entry else "—"
        rows.append([name, report.methods.label(name), runs, head, report.methods.role_of(name) or "none"])
    return Table("methods", "", ["Method", "Label", "Runs", "Head", "Plays the paper's"], rows, [])


def _point(cell: Any) -> str:
    if cell.config.get("budget_s") is not None:
        return f"(budget {cell.config['budget_s']:g} s)"
    return f"(n_B = {cell.config['n_B']})" if cell.config.get("n_B") is not None else ""


def _heads_section(report: Report) -> list[str]:
    """## Heads: the kernel-head methods side by side, and their figure against the baselines."""
    if report.heads_table is None:
        return []
    table = report.heads_table
    lines = ["## Heads", "", to_markdown(table, heading=f"### {table.title}").rstrip(), "",
             f"Files: [CSV](tables/{table.name}.csv), [Markdown](tables/{table.name}.md), "
             f"[LaTeX](tables/{table.name}.tex)", ""]
    if report.heads_figure:
        png, pdf, data = report.heads_figure
        lines += [f"![mAP50 segm vs Train Time per head]({png})", "",
                  f"Files: [PNG]({png}), [PDF]({pdf}), [data (CSV)]({data}). One marker per head (o falkon, "
                  "s ridge, ^ memory_bank, D another head), x the Mask R-CNN baselines; bars ± one std.", ""]
    return lines
