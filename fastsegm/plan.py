"""The experiment grid of a workflow config, and the name of every file in it (torch-free).

`Plan(config)` checks a workflow config against `workflow/schemas/config.schema.yaml` (types,
unknown keys, defaults), then expands its `methods:` table x variants x datasets x trials into
`TrainingRun`s and names every file the DAG reads or writes. The Snakemake rules' input functions
(`workflow/rules/common.smk`) and the tests both call it, so a file has one name in one place.

Results layout (docs/workflow.md)::

    results/{run}/data/ splits/{dataset}/ gt/{dataset}/test.json models/ provenance.json
    results/{run}/{dataset}/{method}/settings.yaml       resolved settings of one method
    results/{run}/{dataset}/{method}/tuning/             tune.csv, best.yaml (tuned sigma / lambda)
    results/{run}/{dataset}/{method}/{variant}/trial{t}/ models/ (+ models.json, timing.csv),
                                                          predictions/, metrics/
    results/{run}/results.csv, timings.csv, methods.yaml  the tidy tables and what the report needs
    paper_figures/{run}/                                 report.md, tables/, figures/, timings/
"""

from __future__ import annotations

import dataclasses
import json
import math
from functools import cached_property
from typing import Any, Iterable, Mapping

from fastsegm.model_index import budget_label
from fastsegm.plan_report import BASE_VARIANT, REPORT_FIGURES, ReportFiles  # noqa: F401  (the plan's API)
# The method config's merge rule (torch-free): nested mappings merge key by key, the rest replaces.
from fastsegm.protocols.method_config import merge
from fastsegm.workflow_config import (PlanError, check_config, check_protocol_sections,  # noqa: F401
                                      load_schema)  # (the plan's API)

#: Where the README explains each dataset's layout (quoted when a root is missing).
DATA_SECTION = "README.md, section 'Real data (paper scale)'"


@dataclasses.dataclass(frozen=True)
class TrainingRun:
    """One training folder: a method's variant on one dataset for one trial.

    kind: "protocol" (kernel heads; `fastsegm train`) or "baseline" (`fastsegm finetune`).
    models: the stems of the model files the run writes (models/{stem}.pt), in a fixed order.
    """

    dataset: str
    method: str
    variant: str
    trial: int
    seed: int
    kind: str
    models: tuple[str, ...]
    folder: str

    @property
    def wildcards(self) -> dict[str, str]:
        return {"dataset": self.dataset, "method": self.method, "variant": self.variant,
                "trial": str(self.trial)}

    def model_files(self) -> list[str]:
        return [f"{self.folder}/models/{stem}.pt" for stem in self.models]

    def prediction_files(self) -> list[str]:
        return [f"{self.folder}/predictions/{stem}.json" for stem in self.models]

    def speed_files(self) -> list[str]:
        """The prediction speed files `fastsegm predict` writes beside the predictions."""
        return [f"{self.folder}/predictions/{stem}.speed.json" for stem in self.models]

    def metrics_files(self) -> list[str]:
        return [f"{self.folder}/metrics/{stem}.json" for stem in self.models]

    @property
    def index_file(self) -> str:
        return f"{self.folder}/models/models.json"

    @property
    def timing_file(self) -> str:
        return f"{self.folder}/models/timing.csv"


class Plan(ReportFiles):
    """The grid of a (checked) workflow config and the paths of its files."""

    def __init__(self, config: Mapping[str, Any], schema: Mapping[str, Any] | None = None):
        self.config = check_config(config, schema)
        self.run = self.config["run"]
        self.root = f"results/{self.run}"
        self.figures = f"paper_figures/{self.run}"
        self._check_methods()
        self._check_data()
        self.spread  # noqa: B018  (checks the spread section now, so a bad key stops the DAG early)

    # -- checks beyond the schema ------------------------------------------------------------
    def _check_methods(self) -> None:
        methods = self.config["methods"]
        for variant, names in self.config["variants"].items():
            for name in names:
                if name not in methods:
                    raise PlanError(f"config key variants.{variant}: {name!r} is not a key of methods "
                                    f"({', '.join(methods)})")
                if variant == "random_init" and "protocol" not in methods[name]:
                    raise PlanError(f"config key variants.random_init: {name!r} is a baseline; the "
                                    f"random-init control is for kernel-head methods")
                if variant in ("incremental", "stream") and methods[name].get("protocol") != "ours":
                    raise PlanError(f"config key variants.{variant}: {name!r} is not of protocol ours; "
                                    f"the {'incremental learner' if variant == 'incremental' else 'stream'} "
                                    f"trains protocol Ours")
                if variant in ("incremental", "stream") and self.head(name) != "falkon":
                    raise PlanError(f"config key variants.{variant}: {name!r} has head {self.head(name)!r}; "
                                    f"the {variant} variant fits FALKON heads")
                if variant == "depth_masks" and "protocol" not in methods[name]:
                    raise PlanError(f"config key variants.depth_masks: {name!r} is a baseline; the depth-mask "
                                    f"variant trains kernel-head methods")
        for name in self.config["contact_sheet"]:
            if name not in methods:
                raise PlanError(f"config key contact_sheet: {name!r} is not a key of methods ({', '.join(methods)})")
        for name in self.config["tuning"]["methods"]:
            if name not in methods or "protocol" not in methods[name]:
                raise PlanError(f"config key tuning.methods: {name!r} is not a kernel-head method of methods")
            if self.config["tuning"]["enabled"] and self.head(name) != "falkon":
                self.tuning_grid(self.head(name))
        check_protocol_sections(self.config)

    def _check_data(self) -> None:
        if self.synthetic:
            return
        for name in self.datasets:
            if not self.dataset_settings(name).get("root"):
                shortcut = (f" (or `--config {name}_root=DIR` on the command line)"
                            if f"{name}_root" in self.config else "")
                raise PlanError(f"config key datasets.{name}.root is not set: the folder of dataset "
                                f"{name!r}{shortcut}; its layout is in {DATA_SECTION}")
        if self.config["pretrain"]["require_weights"] and not self.feature_weights:
            raise PlanError(f"config key coco_weights is not set: the {self.config['pretrain']['preset']} "
                            f"weights file of the FEATURE-TASK (`--config coco_weights=FILE`); see {DATA_SECTION}")

    # -- datasets ----------------------------------------------------------------------------
    @property
    def synthetic(self) -> bool:
        return bool(self.config["synthetic"]["enabled"])

    @property
    def targets(self) -> list[str]:
        return list(self.config["target_datasets"])

    @property
    def datasets(self) -> list[str]:
        """Every dataset the run reads: the FEATURE-TASK (unless weights are given) and the targets."""
        imported = self.feature_weights or self.config["pretrain"]["require_weights"]
        feature = [] if imported else [self.config["feature_dataset"]]
        return feature + self.targets

    def dataset_settings(self, name: str) -> dict[str, Any]:
        settings = dict(self.config["datasets"].get(name, {}))
        shortcut = self.config.get(f"{name}_root")
        if shortcut:
            settings["root"] = shortcut
        return settings

    def dataset_root(self, name: str) -> str:
        if self.synthetic:
            return f"{self.root}/data/{name}"
        return self.dataset_settings(name)["root"]

    def has_depth(self, name: str) -> bool:
        """Whether dataset `name` has the depth frames `fastsegm depth-masks` reads (HO-3D's layout);
        each manifest is read once (the grid asks for every method of every dataset)."""
        from fastsegm.data.manifest import load_manifest

        cache = self.__dict__.setdefault("_has_depth", {})
        if name not in cache:
            cache[name] = load_manifest(name).format == "ho3d"
        return cache[name]

    def depth_root(self, name: str) -> str:
        """The copy of dataset `name` whose masks come from depth (`fastsegm depth-masks`)."""
        return f"{self.root}/data/depth_masks/{name}"

    def depth_summary(self, name: str) -> str:
        return f"{self.depth_root(name)}/depth_masks.json"

    def split_options(self, name: str) -> list[str]:
        settings = {} if self.synthetic else self.dataset_settings(name)
        options = []
        for key, flag in (("keyframes", "--keyframes"), ("val_list", "--val-split")):
            if settings.get(key):
                options += [flag, settings[key]]
        return options

    @property
    def synth_marker(self) -> str:
        return f"{self.root}/data/synth.done"

    def split(self, dataset: str, which: str) -> str:
        return f"{self.root}/splits/{dataset}/{which}.txt"

    def test_gt(self, dataset: str) -> str:
        return f"{self.root}/gt/{dataset}/test.json"

    # -- models ------------------------------------------------------------------------------
    @property
    def feature_weights(self) -> str | None:
        """A weights file to import as the FEATURE-TASK model (no pre-training), or None."""
        return self.config.get("coco_weights") or self.config["pretrain"]["weights"]

    @property
    def feature_model(self) -> str:
        return f"{self.root}/models/feature_model.pt"

    @property
    def random_init_model(self) -> str:
        return f"{self.root}/models/random_init.pt"

    @property
    def provenance(self) -> str:
        return f"{self.root}/provenance.json"

    # -- methods -----------------------------------------------------------------------------
    @property
    def methods(self) -> dict[str, dict[str, Any]]:
        return self.config["methods"]

    def head(self, method: str) -> str | None:
        """The classifier head of a kernel-head method (falkon unless the table says), None for a baseline."""
        entry = self.methods[method]
        return entry.get("head", "falkon") if "protocol" in entry else None

    def kind(self, method: str) -> str:
        return "protocol" if "protocol" in self.methods[method] else "baseline"

    def method_settings(self, dataset: str, method: str) -> dict[str, Any]:
        """The resolved settings of one method on one dataset: what its settings file holds.

        Protocols: a method config section (BS, n_B, benchmark_n_B, extraction, heads) from
        protocol_settings.defaults < datasets.D.all < datasets.D.<protocol> < methods.M.settings.
        Baselines: finetune settings from baseline_settings < methods.M.settings, with `epochs`
        resolved for this dataset and baseline. Only what the method reads, so changing one
        method's values changes no other method's file."""
        entry = self.methods[method]
        if self.kind(method) == "protocol":
            protocols = self.config["protocol_settings"]
            section = merge({"n_B": self.config["n_B"], "benchmark_n_B": self.config["benchmark_n_B"]},
                            protocols.get("defaults", {}))
            per_dataset = protocols.get("datasets", {}).get(dataset, {})
            for key in ("all", entry["protocol"]):
                section = merge(section, per_dataset.get(key, {}))
            section = merge(section, entry.get("settings", {}))
            if section["benchmark_n_B"] not in section["n_B"]:
                section["n_B"] = sorted(set(section["n_B"]) | {section["benchmark_n_B"]})
            return section
        settings = merge(self.config["baseline_settings"], entry.get("settings", {}))
        epochs = settings.get("epochs")
        if isinstance(epochs, Mapping):
            chosen = epochs.get(dataset, epochs.get("default"))
            if isinstance(chosen, Mapping):
                chosen = chosen.get(entry["baseline"], chosen.get("default"))
            if chosen is None:
                raise PlanError(f"config key baseline_settings.epochs has no entry for dataset {dataset!r} "
                                f"and baseline {entry['baseline']!r} (and no 'default')")
            settings["epochs"] = int(chosen)
        return settings

    def settings_json(self, dataset: str, method: str) -> str:
        """The settings of `method_settings` as one JSON line (a Snakemake param: a change re-runs)."""
        settings = self.method_settings(dataset, method)
        if self.kind(method) == "protocol":
            settings = {"defaults": settings}
        return json.dumps(settings, sort_keys=True)

    def settings_file(self, dataset: str, method: str) -> str:
        return f"{self.root}/{dataset}/{method}/settings.yaml"

    def tuned(self, dataset: str, method: str) -> bool:
        return self.config["tuning"]["enabled"] and method in self.config["tuning"]["methods"]

    def tuning_grid(self, head: str) -> dict[str, list]:
        """The tuning grid of a head other than falkon (`tuning.grids.<head>`). Raises PlanError
        when the config gives none."""
        grid = self.config["tuning"].get("grids", {}).get(head)
        if not grid:
            raise PlanError(f"config key tuning.grids.{head} is not set: a tuned method with head {head!r} "
                            f"needs its grid (docs/heads.md#tuning-a-head)")
        return dict(grid)

    def tuning_dir(self, dataset: str, method: str) -> str:
        return f"{self.root}/{dataset}/{method}/tuning"

    def benchmark_n_B(self, dataset: str, method: str) -> int:
        return int(self.method_settings(dataset, method)["benchmark_n_B"])

    # -- the grid ----------------------------------------------------------------------------
    def variants_of(self, method: str, dataset: str | None = None) -> list[str]:
        """The variants a method runs in (on `dataset`, when given): its own configuration, the
        configured ablations and, for a baseline, its budget curve. depth_masks runs only on a
        dataset with depth frames in HO-3D's layout (`has_depth`)."""
        found = [BASE_VARIANT]
        found += [v for v, names in self.config["variants"].items() if method in names
                  and (v != "depth_masks" or dataset is None or self.has_depth(dataset))]
        if self.kind(method) == "baseline" and self.config["budgets_s"]:
            found.append("budgets")
        return found

    def trials_of(self, variant: str, method: str | None = None) -> int:
        """Trials of a variant: the method's own count (else `trials`), capped by variant_trials."""
        own = int(self.methods[method].get("trials", self.config["trials"]) if method else self.config["trials"])
        return min(own, int(self.config["variant_trials"].get(variant, own)))

    def seed(self, trial: int) -> int:
        return int(self.config["seed"]) + int(trial)

    def model_stems(self, dataset: str, method: str, variant: str) -> tuple[str, ...]:
        if variant == "incremental":
            return ("model_incremental",)
        if variant == "stream":
            return ("model_stream",)
        if self.kind(method) == "protocol":
            settings = self.method_settings(dataset, method)
            sweep = settings["n_B"] if variant == BASE_VARIANT else [settings["benchmark_n_B"]]
            return tuple(f"model_nB{int(n)}" for n in sorted(set(int(n) for n in sweep)))
        if variant == BASE_VARIANT:
            return ("model", "one_epoch")
        if variant == "budgets":
            return tuple(f"budget_{budget_label(b)}s" for b in sorted(self.config["budgets_s"]))
        return ("model",)

    def folder(self, dataset: str, method: str, variant: str, trial: int | str) -> str:
        """The training folder; `trial` may be a pattern such as "{trial}" (the rules' wildcard)."""
        return f"{self.root}/{dataset}/{method}/{variant}/trial{trial}"

    def training_run(self, dataset: str, method: str, variant: str, trial: int | str) -> TrainingRun:
        if method not in self.methods:
            raise PlanError(f"no method {method!r} in the config's methods table")
        if variant not in self.variants_of(method, dataset):
            raise PlanError(f"method {method!r} has no variant {variant!r} on {dataset} "
                            f"({', '.join(self.variants_of(method, dataset))})")
        trial = int(trial)
        return TrainingRun(dataset, method, variant, trial, self.seed(trial), self.kind(method),
                           self.model_stems(dataset, method, variant), self.folder(dataset, method, variant, trial))

    @cached_property
    def training_runs(self) -> list[TrainingRun]:
        """Every training folder of the run, in table order (dataset, method, variant, trial)."""
        return [self.training_run(dataset, method, variant, trial)
                for dataset in self.targets for method in self.methods
                for variant in self.variants_of(method, dataset) for trial in range(self.trials_of(variant, method))]

    def training_groups(self) -> list[list[TrainingRun]]:
        """The training runs grouped by (dataset, method, variant): a group's trials differ only
        in their seed (one rule serves them, one rule evaluates them)."""
        groups: dict[tuple[str, str, str], list[TrainingRun]] = {}
        for run in self.training_runs:
            groups.setdefault((run.dataset, run.method, run.variant), []).append(run)
        return list(groups.values())

    def prediction_groups(self) -> list[list[TrainingRun]]:
        """The training runs grouped by (dataset, method): one prediction job predicts every
        model of a method, all variants and trials. Its models sit on one or two networks (the
        random-init control has its own), each loaded once; and one process instead of one per
        variant saves a torch start-up (seconds of CPU each) per variant."""
        groups: dict[tuple[str, str], list[TrainingRun]] = {}
        for run in self.training_runs:
            groups.setdefault((run.dataset, run.method), []).append(run)
        return list(groups.values())

    @property
    def needs_random_init(self) -> bool:
        return bool(self.config["variants"].get("random_init"))

    # -- the spread across pre-training seeds: the `spread` target, never in all_targets ----------
    @cached_property
    def spread(self):
        """The seeds, per-seed runs and files of the `spread` target (fastsegm.spread.plan)."""
        from fastsegm.spread.plan import SpreadPlan

        return SpreadPlan(self)

    def all_targets(self) -> list[str]:
        """What `rule all` asks for: the report and every model, prediction and metrics file.
        Snakemake rebuilds a missing file only when something asks for it (an intermediate file
        whose consumers are up to date is left missing), so naming them all here makes a deleted
        model re-run its training and, through the newer file, everything that reads it."""
        files = []
        for run in self.training_runs:
            files += [*run.model_files(), run.index_file, *run.prediction_files(), *run.speed_files(),
                      *run.metrics_files()]
        return self.report_files() + files


def format_grid_values(values: Iterable[Any]) -> str:
    """`1,10` / `0.05,0.1` / `a,b` for a `fastsegm tune --grid NAME=...` entry."""
    return ",".join(format_float_list([v]) if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
                    for v in values)


def format_float_list(values: Iterable[float]) -> str:
    """`1,2.5,10` for a CLI list option."""
    return ",".join(f"{float(v):g}" if not float(v).is_integer() or math.isinf(v) else str(int(v))
                    for v in values)
