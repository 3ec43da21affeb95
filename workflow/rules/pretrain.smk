# The FEATURE-TASK network: pre-trained in the DAG (tiny / micro scale) or imported from a weights
# file (paper scale: torchvision's COCO Mask R-CNN), and its randomly initialised twin (the control).

if PLAN.feature_weights:

    rule import_feature_model:
        input:
            weights=PLAN.feature_weights,
        output:
            PLAN.feature_model,
        params:
            preset=SETTINGS["pretrain"]["preset"],
            dataset=PLAN.targets[0],
        log:
            f"{R}/logs/import_feature_model.log",
        benchmark:
            f"{R}/benchmarks/import_feature_model.tsv"
        threads: 1
        resources:
            mem_mb=8000,
            runtime=30,
        shell:
            "fastsegm import-weights --preset {params.preset} --weights {input.weights}"
            " --out {output} > {log} 2>&1"

else:

    rule write_pretrain_settings:
        output:
            f"{R}/models/pretrain_settings.yaml",
        params:
            settings=json.dumps(SETTINGS["pretrain"]["settings"], sort_keys=True),
        log:
            f"{R}/logs/write_pretrain_settings.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=2,
        shell:
            "fastsegm write-settings --json {params.settings:q} --out {output} > {log} 2>&1"

    rule pretrain_feature_model:
        input:
            settings=f"{R}/models/pretrain_settings.yaml",
            train=split_file(SETTINGS["feature_dataset"], "train"),
            val=split_file(SETTINGS["feature_dataset"], "val"),
        output:
            model=PLAN.feature_model,
            curve=PLAN.pretrain_curve,
        params:
            preset=SETTINGS["pretrain"]["preset"],
            dataset=SETTINGS["feature_dataset"],
            root=PLAN.dataset_root(SETTINGS["feature_dataset"]),
            seed=SETTINGS["pretrain"]["seed"],
        log:
            f"{R}/logs/pretrain_feature_model.log",
        benchmark:
            f"{R}/benchmarks/pretrain_feature_model.tsv"
        threads: THREADS["pretrain"]
        resources:
            mem_mb=minutes(4000, 32000),
            runtime=minutes(30, 48 * 60),
            gpu=GPU,
        shell:
            "fastsegm pretrain --preset {params.preset} --dataset {params.dataset} --root {params.root}"
            " --train-split {input.train} --val-split {input.val} --config {input.settings} --seed {params.seed}"
            " --out {output.model} --curve-csv {output.curve} --threads {threads} " + DEVICE + " > {log} 2>&1"


rule make_random_init:
    input:
        PLAN.feature_model,
    output:
        PLAN.random_init_model,
    params:
        seed=SETTINGS["pretrain"]["seed"],
    log:
        f"{R}/logs/make_random_init.log",
    benchmark:
        f"{R}/benchmarks/make_random_init.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    shell:
        "fastsegm random-init --like {input} --seed {params.seed} --out {output} > {log} 2>&1"
