# The spread of every mAP across pre-training seeds and across trials: `snakemake --cores 2 spread`
# (never part of `rule all`; docs/workflow.md, "Spread across pre-training seeds").
# With several spread.pretrain_seeds, the run's own pre-training seed is the run itself (its
# results.csv and its report's claims.csv), and the whole workflow is instantiated once per other
# seed as a Snakemake module: run {run}_p{s}, its config made by fastsegm.spread.plan (that seed,
# the spread's methods and variants, a single-seed spread section, so a module declares no modules
# of its own). Its rules are named pretrain_seed{s}_{rule}; its `all` and `spread` are left out.
SPREAD = PLAN.spread

if SPREAD.several:
    for _seed in SPREAD.module_seeds:
        _spread_module = SPREAD.module_name(_seed)
        _spread_prefix = f"{_spread_module}_"

        module:
            name:
                _spread_module
            snakefile:
                "../../Snakefile"
            config:
                SPREAD.seed_config(_seed)

        # Dynamic module: `_spread_module` / `_spread_prefix` are looked up as variables.
        use rule * from _spread_module exclude all, spread as _spread_prefix*


rule spread:
    input:
        results=SPREAD.results_files(),
        claims=SPREAD.claims_files(),
    output:
        csv=SPREAD.csv,
        md=SPREAD.md,
        **({"claims": SPREAD.claims_csv} if SPREAD.several else {}),
    params:
        seeds=" ".join(str(s) for s in SPREAD.seeds),
        claims=f"--claims {' '.join(SPREAD.claims_files())} --out-claims-csv {SPREAD.claims_csv}"
        if SPREAD.several else "",
    log:
        f"{R}/logs/spread.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "fastsegm spread --results {input.results} --pretrain-seeds {params.seeds} --out-csv {output.csv}"
        " --out-md {output.md} {params.claims} > {log} 2>&1"
