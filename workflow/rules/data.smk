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


# Ground truth from depth (the depth_masks variant): a copy of an HO-3D-layout dataset whose masks
# are the closest depth blob of each frame, kept when coherent with its neighbours. Its
# depth_masks.json (inside the folder) says how many frames were kept and their IoU with the
# true masks; the report prints it beside the variant's accuracy.
rule derive_depth_masks:
    input:
        synth_marker,
    output:
        directory(f"{R}/data/depth_masks/{{dataset}}"),
    params:
        root=dataset_root,
    log:
        f"{R}/logs/derive_depth_masks/{{dataset}}.log",
    benchmark:
        f"{R}/benchmarks/derive_depth_masks/{{dataset}}.tsv"
    threads: 1
    resources:
        mem_mb=minutes(2000, 8000),
        runtime=minutes(10, 240),
    shell:
        "fastsegm depth-masks --dataset {wildcards.dataset} --root {params.root} --out {output} > {log} 2>&1"
