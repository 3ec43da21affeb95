# Prediction, evaluation, then the tidy tables.
#   predict_models        every model of a method (all its variants and trials) in one process:
#                         each network loaded once, its trunk computed once per test image;
#                         each model's test images per second beside its predictions
#   evaluate_predictions  every prediction of one training folder against the test ground truth
#                         (no torch)
#   tabulate_results      every metrics file, timing CSV, speed and stream file -> results.csv, timings.csv,
#                         per_class.csv

# Prediction runs once per (dataset, method) for all its variants and trials (Plan.prediction_groups).
for _group in PLAN.prediction_groups():
    _tag = f"{_group[0].dataset}_{_group[0].method}"

    rule:
        name:
            f"predict_models_{_tag}"
        input:
            models=[path for run in _group for path in run.model_files()],
            indexes=[run.index_file for run in _group],
            test=split_file(_group[0].dataset, "test"),
        output:
            [path for run in _group for path in run.prediction_files()],
            speed=[path for run in _group for path in run.speed_files()],
        params:
            dataset=_group[0].dataset,
            root=PLAN.dataset_root(_group[0].dataset),
            out=" ".join(f"{run.folder}/predictions" for run in _group),
        log:
            f"{R}/logs/predict_models/{_tag}.log",
        benchmark:
            f"{R}/benchmarks/predict_models/{_tag}.tsv"
        threads: THREADS["predict"]
        resources:
            mem_mb=minutes(4000, 16000),
            runtime=minutes(10, 240),
            gpu=GPU,
        shell:
            "fastsegm predict --models {input.indexes} --dataset {params.dataset} --root {params.root}"
            " --split {input.test} --out-dir {params.out} --threads {threads} " + DEVICE + " > {log} 2>&1"


for _group in PLAN.training_groups():
    _tag = f"{_group[0].dataset}_{_group[0].method}_{_group[0].variant}"
    _run = _group[0]
    _folder = PLAN.folder(_run.dataset, _run.method, _run.variant, "{trial}")

    rule:
        name:
            f"evaluate_predictions_{_tag}"
        input:
            predictions=[f"{_folder}/predictions/{stem}.json" for stem in _run.models],
            index=f"{_folder}/models/models.json",
            gt=PLAN.test_gt(_run.dataset),
        output:
            [f"{_folder}/metrics/{stem}.json" for stem in _run.models],
        params:
            pred=f"{_folder}/predictions",
            out=f"{_folder}/metrics",
            unit=SETTINGS["bootstrap_unit"],
        log:
            f"{R}/logs/evaluate_predictions/{_tag}_trial{{trial}}.log",
        benchmark:
            f"{R}/benchmarks/evaluate_predictions/{_tag}_trial{{trial}}.tsv"
        threads: 1
        resources:
            mem_mb=minutes(2000, 16000),
            runtime=minutes(10, 120),
        shell:
            "fastsegm evaluate --gt {input.gt} --models {input.index} --pred-dir {params.pred}"
            " --out-dir {params.out} --bootstrap-unit {params.unit} > {log} 2>&1"


rule tabulate_results:
    input:
        metrics=PLAN.metrics_files(),
        timings=PLAN.timing_files(),
        speeds=PLAN.speed_files(),
        streams=PLAN.stream_files(),
    output:
        results=PLAN.results_csv,
        timings=PLAN.timings_csv,
        per_class=PLAN.per_class_csv,
    log:
        f"{R}/logs/tabulate_results.log",
    benchmark:
        f"{R}/benchmarks/tabulate_results.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "fastsegm tabulate --metrics {input.metrics} --timings {input.timings} --speeds {input.speeds}"
        " --streams {input.streams}"
        " --results-csv {output.results} --timings-csv {output.timings} --per-class-csv {output.per_class}"
        " > {log} 2>&1"
