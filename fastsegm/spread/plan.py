"""What the `spread` target runs: the workflow's grid once per pre-training seed (torch-free).

With one seed (the default: `pretrain.seed`) the spread reads the run's own results.csv, so it
is the spread across trials of the run as it is. With several (`spread.pretrain_seeds`), the
run's own pre-training seed, when it is one of them, is the run itself (its results and its
claims, as `rule all` makes them: no second copy of the most expensive grid), and every other
seed s is an ordinary run of the workflow named `{run}_p{s}` (results/{run}_p{s}/): the config
with `pretrain.seed: s`, restricted to `spread.methods` and `spread.variants`. An ordinary run
rather than a folder inside results/{run}/ because then every file of a seed's grid is named by
the same Plan code as any run's, the DAG instantiates the whole workflow per seed as a Snakemake
module (workflow/rules/spread.smk), and the main run's folder and `rule all` are untouched.
Each seed's run synthesises its own copy of the data (the same seed, hence the same images):
cheap at the synthetic scales, and it keeps a seed's run self-contained. Each seed's run also
decides the claims (its report's claims.csv), so the spread says which verdicts change with the
pre-trained network.
"""

from __future__ import annotations

import copy
from functools import cached_property
from typing import TYPE_CHECKING, Any

from fastsegm.workflow_config import PlanError

if TYPE_CHECKING:  # the plan imports this module lazily; no import cycle at run time
    from fastsegm.plan import Plan

#: The variant name of the baselines' budget curve (`budgets_s`; not a key of `variants`).
BUDGETS = "budgets"


class SpreadPlan:
    """The pre-training seeds of a (checked) plan, the config of each seed's run, the files."""

    def __init__(self, plan: "Plan"):
        self.plan = plan
        section = plan.config["spread"]
        seeds = section["pretrain_seeds"]
        self.seeds: list[int] = [int(plan.config["pretrain"]["seed"])] if seeds is None else [int(s) for s in seeds]
        if len(set(self.seeds)) != len(self.seeds):
            raise PlanError(f"config key spread.pretrain_seeds: {self.seeds} repeats a seed")
        if self.several and plan.feature_weights:
            raise PlanError("config key spread.pretrain_seeds: several pre-training seeds need the FEATURE-TASK "
                            "network pre-trained in the DAG, but a weights file is imported (pretrain.weights "
                            "or coco_weights)")
        names = list(plan.methods)
        self.methods: list[str] = names if section["methods"] is None else list(section["methods"])
        for name in self.methods:
            if name not in plan.methods:
                raise PlanError(f"config key spread.methods: {name!r} is not a key of methods ({', '.join(names)})")
        # The schema's enum checks the names; null is every ablation and the budget curve.
        every = [*plan.config["variants"], BUDGETS]
        self.variants: list[str] = every if section["variants"] is None else list(section["variants"])

    @property
    def several(self) -> bool:
        """Whether the spread runs a grid per seed (else it reads the run's own results.csv)."""
        return len(self.seeds) > 1

    # -- the runs of the seeds -----------------------------------------------------------------
    @property
    def own_seed(self) -> int:
        """The run's own pre-training seed (`pretrain.seed`): that seed's grid is the run itself."""
        return int(self.plan.config["pretrain"]["seed"])

    @property
    def module_seeds(self) -> list[int]:
        """The seeds whose grid is a run of its own (a Snakemake module): all but the run's own."""
        return [seed for seed in self.seeds if seed != self.own_seed] if self.several else []

    def run_name(self, seed: int) -> str:
        return f"{self.plan.run}_p{seed}" if seed in self.module_seeds else self.plan.run

    def module_name(self, seed: int) -> str:
        """The Snakemake module of a seed's grid; its rules are named `{module}_{rule}`."""
        return f"pretrain_seed{seed}"

    def seed_config(self, seed: int) -> dict[str, Any]:
        """The workflow config of seed `seed`'s run: the plan's checked config with its run name,
        its pre-training seed, only the spread's methods and variants, and a single-seed spread
        section (so that its own Snakefile declares no modules of its own)."""
        if seed not in self.module_seeds:
            raise PlanError(f"config key spread.pretrain_seeds: seed {seed} is the run's own pre-training seed "
                            "(or the only one); the spread reads the run itself")
        config = copy.deepcopy(self.plan.config)
        keep = set(self.methods)
        config["run"] = self.run_name(seed)
        config["pretrain"]["seed"] = int(seed)
        config["methods"] = {k: v for k, v in config["methods"].items() if k in keep}
        config["variants"] = {v: [m for m in names if m in keep] if v in self.variants else []
                              for v, names in config["variants"].items()}
        if BUDGETS not in self.variants:
            config["budgets_s"] = []
        config["tuning"]["methods"] = [m for m in config["tuning"]["methods"] if m in keep]
        config["contact_sheet"] = [m for m in config["contact_sheet"] if m in keep]
        config["spread"] = {"pretrain_seeds": [int(seed)], "methods": None, "variants": None}
        return config

    @cached_property
    def seed_plans(self) -> dict[int, "Plan"]:
        """The Plan of each seed's run, in `seeds` order (the plan itself for its own seed or when
        there is one seed)."""
        from fastsegm.plan import Plan

        return {seed: Plan(self.seed_config(seed)) if seed in self.module_seeds else self.plan
                for seed in self.seeds}

    def results_files(self) -> list[str]:
        """The results.csv of each seed, in `seeds` order: what the spread reads."""
        return [plan.results_csv for plan in self.seed_plans.values()]

    def claims_files(self) -> list[str]:
        """The claims.csv of each seed's report, in `seeds` order (with several seeds: which
        verdicts hold for every pre-trained network). Empty with one seed: the run's report has them."""
        return [plan.claims_csv for plan in self.seed_plans.values()] if self.several else []

    # -- the spread's own files ----------------------------------------------------------------
    @property
    def csv(self) -> str:
        return f"{self.plan.root}/spread.csv"

    @property
    def md(self) -> str:
        return f"{self.plan.root}/spread.md"

    @property
    def claims_csv(self) -> str:
        """Each claim's status under each seed and whether it is the same for all."""
        return f"{self.plan.root}/spread_claims.csv"
