# Data stage: synthetic datasets (tiny / micro scale) and the split lists of every dataset.


rule write_synthetic_data:
    output:
        touch(f"results/{RUN}/data/synth.done"),
    params:
        out=f"results/{RUN}/data",
        scale=config["synthetic"]["scale"],
        seed=config["synthetic"]["seed"],
    log:
        f"results/{RUN}/logs/synth.log",
    benchmark:
        f"results/{RUN}/benchmarks/synth.tsv"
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
        train=f"results/{RUN}/splits/{{dataset}}/train.txt",
        val=f"results/{RUN}/splits/{{dataset}}/val.txt",
        test=f"results/{RUN}/splits/{{dataset}}/test.txt",
    params:
        root=root_of_dataset,
        options=split_options,
        out=f"results/{RUN}/splits/{{dataset}}",
    log:
        f"results/{RUN}/logs/splits_{{dataset}}.log",
    benchmark:
        f"results/{RUN}/benchmarks/splits_{{dataset}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "fastsegm splits --dataset {wildcards.dataset} --root {params.root} {params.options}"
        " --out {params.out} > {log} 2>&1"
