# Data stage: the synthetic datasets (tiny / micro scale), the split lists of every dataset and the
# test ground truth of every TARGET-TASK.


rule write_synthetic_data:
    output:
        touch(PLAN.synth_marker),
    params:
        out=f"{R}/data",
        scale=SETTINGS["synthetic"]["scale"],
        seed=SETTINGS["synthetic"]["seed"],
    log:
        f"{R}/logs/write_synthetic_data.log",
    benchmark:
        f"{R}/benchmarks/write_synthetic_data.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "fastsegm synth --scale {params.scale} --seed {params.seed} --out {params.out} > {log} 2>&1"


rule materialise_splits:
    input:
        synth_marker,
    output:
        train=f"{R}/splits/{{dataset}}/train.txt",
        val=f"{R}/splits/{{dataset}}/val.txt",
        test=f"{R}/splits/{{dataset}}/test.txt",
    params:
        root=dataset_root,
        options=split_options,
        out=f"{R}/splits/{{dataset}}",
    log:
        f"{R}/logs/materialise_splits/{{dataset}}.log",
    benchmark:
        f"{R}/benchmarks/materialise_splits/{{dataset}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=minutes(5, 30),
    shell:
        "fastsegm splits --dataset {wildcards.dataset} --root {params.root} {params.options}"
        " --out {params.out} > {log} 2>&1"


rule export_test_gt:
    input:
        split=f"{R}/splits/{{dataset}}/test.txt",
    output:
        f"{R}/gt/{{dataset}}/test.json",
    params:
        root=dataset_root,
    log:
        f"{R}/logs/export_test_gt/{{dataset}}.log",
    benchmark:
        f"{R}/benchmarks/export_test_gt/{{dataset}}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=minutes(5, 60),
    shell:
        "fastsegm export-gt --dataset {wildcards.dataset} --root {params.root} --split {input.split}"
        " --out {output} > {log} 2>&1"
