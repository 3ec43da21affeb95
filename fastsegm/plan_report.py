"""The files of a plan's tidy tables and report (torch-free): a part of `fastsegm.plan.Plan`.

`ReportFiles` is mixed into Plan: it names results.csv / timings.csv / per_class.csv, the inputs the
report reads (metrics, timing, tuning and incremental files) and the report's own files (figures,
contact sheets). It uses only Plan's grid (`training_runs`, `targets`, `methods`, ...).
"""

from __future__ import annotations

from typing import Any

#: The report's figures, one of each per target dataset (figures/{kind}_{dataset}.png).
REPORT_FIGURES = ("tradeoff", "pr", "per_class", "phases")
#: The variant of a method's own configuration (the folder name; meta.variant is null for it).
BASE_VARIANT = "base"


class ReportFiles:
    """The tidy tables' and the report's file names of a Plan."""

    # -- tidy tables and the report ------------------------------------------------------------
    @property
    def results_csv(self) -> str:
        return f"{self.root}/results.csv"

    @property
    def timings_csv(self) -> str:
        return f"{self.root}/timings.csv"

    @property
    def per_class_csv(self) -> str:
        return f"{self.root}/per_class.csv"

    @property
    def methods_yaml(self) -> str:
        return f"{self.root}/methods.yaml"

    @property
    def pretrain_curve(self) -> str | None:
        """The pre-training learning curve (pretrain_curve.csv); None when the network is imported."""
        return None if self.feature_weights else f"{self.root}/models/pretrain_curve.csv"

    def metrics_files(self) -> list[str]:
        return [path for run in self.training_runs for path in run.metrics_files()]

    def timing_files(self) -> list[str]:
        return [run.timing_file for run in self.training_runs]

    def speed_files(self) -> list[str]:
        return [path for run in self.training_runs for path in run.speed_files()]

    def incremental_files(self) -> list[str]:
        """The incremental.csv of every incremental run (one row per object taught): the report's
        incremental curves."""
        return [f"{run.folder}/models/incremental.csv" for run in self.training_runs if run.variant == "incremental"]

    def false_positive_files(self) -> list[str]:
        """The false_positives.csv of every incremental run: the report's false-positive tables."""
        return [f"{run.folder}/models/false_positives.csv" for run in self.training_runs
                if run.variant == "incremental"]

    def stream_files(self) -> list[str]:
        """The stream.json of every stream run (`fastsegm stream`): joined to its metrics in results.csv."""
        return [f"{run.folder}/models/stream.json" for run in self.training_runs if run.variant == "stream"]

    def depth_targets(self) -> list[str]:
        """The target datasets on which some method trains on depth-derived masks."""
        return [d for d in self.targets if any(r.dataset == d and r.variant == "depth_masks"
                                               for r in self.training_runs)]

    def depth_summaries(self) -> list[str]:
        """The depth_masks.json of each depth target: what the depth extraction kept."""
        return [self.depth_summary(d) for d in self.depth_targets()]

    def tuning_files(self) -> list[str]:
        """The tune.csv of every tuned (dataset, method): the report shows their grids."""
        return [f"{self.tuning_dir(d, m)}/tune.csv" for d in self.targets for m in self.methods
                if self.kind(m) == "protocol" and self.tuned(d, m)]

    def report_methods(self) -> dict[str, Any]:
        """What the report needs of the config: methods in table order with label, colour and
        role, the variants, the trial counts (written to methods.yaml by the DAG)."""
        methods = []
        for name, entry in self.methods.items():
            row = {"name": name, "label": entry.get("label", name), "color": entry.get("color"),
                   "kind": self.kind(name)}
            if "trials" in entry:
                row["trials"] = int(entry["trials"])
            if row["kind"] == "protocol":
                row.update(protocol=entry["protocol"], head=self.head(name),
                           benchmark_n_B={d: self.benchmark_n_B(d, name) for d in self.targets})
            else:
                row.update(baseline=entry["baseline"])
            methods.append(row)
        return {"methods": methods, "variants": {k: list(v) for k, v in self.config["variants"].items()},
                "trials": int(self.config["trials"]), "variant_trials": dict(self.config["variant_trials"])}

    @property
    def claims_csv(self) -> str:
        """The report's verdict on every claim and dataset (`fastsegm report`)."""
        return f"{self.figures}/claims.csv"

    def report_files(self) -> list[str]:
        """The report's files the DAG declares: report.md, the claims, each dataset's figures, the
        contact sheets and the pre-training curve."""
        sheets = [self.contact_sheet_file(d) for d in self.targets] if self.config["contact_sheet"] else []
        curve = [f"{self.figures}/figures/pretrain_curve.png"] if self.pretrain_curve else []
        return ([f"{self.figures}/report.md", self.claims_csv]
                + [f"{self.figures}/figures/{kind}_{d}.png" for d in self.targets for kind in self.figure_kinds(d)]
                + sheets + curve)

    def contact_sheet_predictions(self, dataset: str) -> dict[str, str]:
        """The predictions the contact sheet of `dataset` draws: method label -> the COCO results
        JSON of the method's first trial at its benchmark configuration."""
        chosen = {}
        for method in self.config["contact_sheet"]:
            stem = (f"model_nB{self.benchmark_n_B(dataset, method)}" if self.kind(method) == "protocol"
                    else "model")
            folder = self.folder(dataset, method, BASE_VARIANT, 0)
            chosen[self.methods[method].get("label", method)] = f"{folder}/predictions/{stem}.json"
        return chosen

    def contact_sheet_file(self, dataset: str) -> str:
        return f"{self.figures}/figures/contact_sheet_{dataset}.png"

    def figure_kinds(self, dataset: str) -> tuple[str, ...]:
        """The report's figures of `dataset`: REPORT_FIGURES, and the incremental curve where a
        method runs the incremental variant on it."""
        return REPORT_FIGURES + (("incremental",) if dataset in self.incremental_targets() else ())

    def incremental_targets(self) -> list[str]:
        """The target datasets on which some method runs the incremental variant (each has an
        incremental figure)."""
        return [d for d in self.targets if any(r.dataset == d and r.variant == "incremental"
                                               for r in self.training_runs)]

