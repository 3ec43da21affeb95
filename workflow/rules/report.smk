# The report: what it needs of the config (methods.yaml), the run's provenance, and the rendering.
# Rendering reads only the tidy tables, so changing a label or a colour re-runs this stage alone.


rule write_report_methods:
    output:
        PLAN.methods_yaml,
    params:
        methods=json.dumps(PLAN.report_methods(), sort_keys=True),
    log:
        f"{R}/logs/write_report_methods.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=2,
    shell:
        "fastsegm write-settings --json {params.methods:q} --out {output} > {log} 2>&1"


rule write_provenance:
    input:
        PLAN.feature_model,
    output:
        PLAN.provenance,
    params:
        config=json.dumps(SETTINGS, sort_keys=True),
    log:
        f"{R}/logs/write_provenance.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "fastsegm provenance --config-json {params.config:q} --seed " + str(SETTINGS["seed"]) +
        " " + DEVICE + " --out {output} > {log} 2>&1"


for _dataset in PLAN.targets if SETTINGS["contact_sheet"] else []:

    rule:
        name:
            f"draw_contact_sheet_{_dataset}"
        input:
            predictions=list(PLAN.contact_sheet_predictions(_dataset).values()),
            split=split_file(_dataset, "test"),
        output:
            report(PLAN.contact_sheet_file(_dataset), caption="../report/contact_sheet.rst",
                   category="Test predictions", labels={"dataset": _dataset}),
        params:
            columns=" ".join(f"--pred {shlex.quote(label + '=' + path)}"
                             for label, path in PLAN.contact_sheet_predictions(_dataset).items()),
            dataset=_dataset,
            root=PLAN.dataset_root(_dataset),
        log:
            f"{R}/logs/draw_contact_sheet/{_dataset}.log",
        threads: 1
        resources:
            mem_mb=1000,
            runtime=5,
        shell:
            "fastsegm contact-sheet --dataset {params.dataset} --root {params.root} --split {input.split}"
            " {params.columns} --out {output} > {log} 2>&1"


rule render_report:
    input:
        results=PLAN.results_csv,
        timings=PLAN.timings_csv,
        per_class=PLAN.per_class_csv,
        methods=PLAN.methods_yaml,
        provenance=PLAN.provenance,
        tuning=PLAN.tuning_files(),
        incremental=PLAN.incremental_files(),
        false_positives=PLAN.false_positive_files(),
        depth=[PLAN.depth_root(d) for d in PLAN.depth_targets()],
        sheets=[PLAN.contact_sheet_file(d) for d in PLAN.targets] if SETTINGS["contact_sheet"] else [],
        curve=PLAN.pretrain_curve or [],
    output:
        report(f"{FIG}/report.md", caption="../report/report.rst", category="Report"),
        f"{FIG}/claims.csv",
        [report(f"{FIG}/figures/tradeoff_{d}.png", caption="../report/tradeoff.rst", category="Trade-off",
                labels={"dataset": d}) for d in PLAN.targets],
        [report(f"{FIG}/figures/pr_{d}.png", caption="../report/pr.rst", category="Precision-recall",
                labels={"dataset": d}) for d in PLAN.targets],
        [report(f"{FIG}/figures/per_class_{d}.png", caption="../report/per_class.rst", category="Per-class AP",
                labels={"dataset": d}) for d in PLAN.targets],
        [report(f"{FIG}/figures/phases_{d}.png", caption="../report/phases.rst", category="Train Time by phase",
                labels={"dataset": d}) for d in PLAN.targets],
        [report(f"{FIG}/figures/incremental_{d}.png", caption="../report/incremental.rst",
                category="Taught object by object", labels={"dataset": d}) for d in PLAN.incremental_targets()],
        [report(f"{FIG}/figures/pretrain_curve.png", caption="../report/pretrain_curve.rst",
                category="Pre-training")] if PLAN.pretrain_curve else [],
        report(directory(f"{FIG}/tables"), patterns=["{name}.csv"], caption="../report/tables.rst",
               category="Tables"),
        report(directory(f"{FIG}/timings"), patterns=["{name}.csv"], caption="../report/timings.rst",
               category="Timings"),
    params:
        out=FIG,
        depth=" ".join(PLAN.depth_summaries()),
    log:
        f"{R}/logs/render_report.log",
    benchmark:
        f"{R}/benchmarks/render_report.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "fastsegm report --results-csv {input.results} --timings-csv {input.timings} --per-class-csv {input.per_class}"
        " --methods {input.methods} --provenance {input.provenance} --tuning {input.tuning}"
        " --incremental {input.incremental} --false-positives {input.false_positives}"
        " --depth-masks {params.depth} --contact-sheets {input.sheets}"
        + (" --pretrain-curve {input.curve}" if PLAN.pretrain_curve else "") +
        " --out {params.out} > {log} 2>&1"
