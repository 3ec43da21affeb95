# The Mask R-CNN baselines: one fine-tuning job per (dataset, method, variant, trial).
#   base        up to the configured epochs, the best validation epoch kept (model.pt), and its
#               first epoch saved on the way (one_epoch.pt: the shuffled side of the 1-epoch ablation)
#   no_shuffle  1 epoch in stream order (the other side)
#   budgets     the model at each training-clock budget of budgets_s (the trade-off curves)


def finetune_options(run):
    if run.variant == "no_shuffle":
        return "--epochs 1 --no-shuffle --variant no_shuffle"
    if run.variant == "budgets":
        return f"--time-budget {format_float_list(SETTINGS['budgets_s'])}"
    return f"--val-split {split_file(run.dataset, 'val')} --one-epoch-snapshot"


for _group in PLAN.training_groups():
    _run = _group[0]
    if _run.kind != "baseline":
        continue
    _folder = PLAN.folder(_run.dataset, _run.method, _run.variant, "{trial}")
    _tag = f"{_run.dataset}_{_run.method}_{_run.variant}"

    rule:
        name:
            f"finetune_baseline_{_tag}"
        input:
            model=PLAN.feature_model,
            train=split_file(_run.dataset, "train"),
            val=split_file(_run.dataset, "val"),
            settings=PLAN.settings_file(_run.dataset, _run.method),
        output:
            models=[f"{_folder}/models/{stem}.pt" for stem in _run.models],
            index=f"{_folder}/models/models.json",
            timing=f"{_folder}/models/timing.csv",
        params:
            baseline=PLAN.methods[_run.method]["baseline"],
            method=_run.method,
            dataset=_run.dataset,
            root=PLAN.dataset_root(_run.dataset),
            seed=lambda wildcards: PLAN.seed(int(wildcards.trial)),
            options=finetune_options(_run),
            out=f"{_folder}/models",
        log:
            f"{R}/logs/finetune_baseline/{_tag}_trial{{trial}}.log",
        benchmark:
            f"{R}/benchmarks/finetune_baseline/{_tag}_trial{{trial}}.tsv"
        threads: THREADS["finetune"]
        resources:
            mem_mb=minutes(4000, 32000),
            runtime=minutes(30, 24 * 60),
            gpu=GPU,
        shell:
            "fastsegm finetune --baseline {params.baseline} --method {params.method} --model {input.model}"
            " --dataset {params.dataset} --root {params.root} --train-split {input.train} --config {input.settings}"
            " {params.options} --trial {wildcards.trial} --seed {params.seed} --run " + RUN +
            " --out {params.out} --threads {threads} " + DEVICE + " > {log} 2>&1"
