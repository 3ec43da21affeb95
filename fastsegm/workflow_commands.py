"""The small steps only the workflow needs: `write-settings`, `provenance`, `plan`, `job-times`.

`write-settings` turns a JSON value the DAG resolved from its config (one method's settings, the
report's methods table) into a YAML file a later step reads with `--config`; the DAG passes the
JSON as a rule parameter, so a changed value re-runs exactly the jobs that read it. `provenance`
records what produced a run. `plan` prints the grid a config expands to. `job-times` sums a
finished run's benchmark files per rule: where its time went.
"""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    settings = subparsers.add_parser(
        "write-settings", help="write a JSON value as a YAML settings file (a workflow step)",
        description="Write the JSON object of --json to OUT as YAML, atomically.")
    settings.add_argument("--json", required=True, dest="value", help="a JSON object")
    settings.add_argument("--out", required=True, help="YAML file to write")
    settings.set_defaults(func=run_write_settings)

    from fastsegm.cli_options import torch_options

    prov = subparsers.add_parser(
        "provenance", parents=[torch_options(threads=False)], help="record a run's provenance: config, git revision, versions, device",
        description="Write OUT (JSON): the resolved config given, the seed, the git revision, the "
                    "library versions, the device and the host.")
    prov.add_argument("--config-json", required=True, help="the run's resolved config, a JSON object")
    prov.add_argument("--seed", type=int, default=None, help="the run's base seed")
    prov.add_argument("--out", required=True, help="JSON file to write")
    prov.set_defaults(func=run_provenance)

    plan = subparsers.add_parser(
        "plan", help="print the experiment grid of a workflow config",
        description="Check a workflow config (workflow/config/*.yaml) against its schema and print "
                    "one line per training folder: dataset, method, variant, trial, seed, models.")
    plan.add_argument("--config", action="append", required=True, metavar="YAML",
                      help="workflow config file; repeat to merge, later files winning")
    plan.set_defaults(func=run_plan)

    times = subparsers.add_parser(
        "job-times", help="a finished run's time per rule, from its Snakemake benchmark files",
        description="Read every benchmark file under --benchmarks (results/{run}/benchmarks/: "
                    "{rule}.tsv or {rule}/{job}.tsv) and print, per rule, the jobs, the median and the "
                    "largest job's wall seconds, the sums of wall and CPU seconds and the largest memory, "
                    "costliest first (docs/workflow.md#jobs).")
    times.add_argument("--benchmarks", required=True, metavar="DIR", help="a run's benchmarks folder")
    times.add_argument("--out-csv", help="also write the rows to this CSV")
    times.set_defaults(func=run_job_times)


def _json_object(text: str, flag: str) -> dict:
    import json

    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{flag}: not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag}: expected a JSON object, got {type(value).__name__}")
    return value


def run_write_settings(args: argparse.Namespace) -> int:
    import yaml

    from fastsegm.atomic import write_text

    value = _json_object(args.value, "--json")
    write_text(args.out, yaml.safe_dump(value, sort_keys=False, default_flow_style=False))
    return 0


def run_provenance(args: argparse.Namespace) -> int:
    from fastsegm.atomic import write_json
    from fastsegm.provenance import collect

    write_json(args.out, collect(_json_object(args.config_json, "--config-json"), args.seed, args.device))
    return 0


def run_plan(args: argparse.Namespace) -> int:
    from fastsegm.config_files import read_yaml_mapping
    from fastsegm.plan import Plan, merge

    config: dict = {}
    for path in args.config:
        config = merge(config, read_yaml_mapping(path, "workflow config"))
    plan = Plan(config)
    for run in plan.training_runs:
        print(f"{run.dataset}\t{run.method}\t{run.variant}\ttrial{run.trial}\tseed {run.seed}\t"
              f"{','.join(run.models)}")
    print(f"{len(plan.training_runs)} training folders, {len(plan.metrics_files())} models")
    return 0


def run_job_times(args: argparse.Namespace) -> int:
    from fastsegm.job_times import job_times, job_times_text, write_job_times

    rows = job_times(args.benchmarks)
    if args.out_csv:
        write_job_times(rows, args.out_csv)
    print(job_times_text(rows))
    return 0
