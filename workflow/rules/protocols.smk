# The kernel-head methods (Ours, Ours Serial, O-OS, and any head of the methods table): each
# method's resolved settings, its sigma / lambda tuned on the validation split, and one training
# job per (dataset, method, variant, trial) that fits its whole n_B sweep on one extraction.


rule write_method_settings:
    output:
        f"{R}/{{dataset}}/{{method}}/settings.yaml",
    params:
        # The method's resolved settings: a change to this method's values re-runs its jobs only.
        settings=settings_json,
    log:
        f"{R}/logs/write_method_settings/{{dataset}}_{{method}}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=2,
    shell:
        "fastsegm write-settings --json {params.settings:q} --out {output} > {log} 2>&1"


def tune_inputs(wildcards):
    return {"model": PLAN.feature_model, "train": split_file(wildcards.dataset, "train"),
            "val": split_file(wildcards.dataset, "val"),
            "settings": PLAN.settings_file(wildcards.dataset, wildcards.method)}


def tune_params(wildcards):
    entry = PLAN.methods[wildcards.method]
    tuning = SETTINGS["tuning"]
    n_B = tuning["n_B"] or PLAN.benchmark_n_B(wildcards.dataset, wildcards.method)
    head = PLAN.head(wildcards.method)
    common = f"--protocol {entry['protocol']} --method {wildcards.method} --head {head} --n-b {n_B} --seed {tuning['seed']}"
    if tuning["val_images"]:
        common += f" --val-images {tuning['val_images']}"
    if head == "falkon":
        return f"{common} --sigma {format_float_list(tuning['sigma'])} --lambda {format_float_list(tuning['lambda'])}"
    grid = " ".join(f"{name}={format_grid_values(values)}" for name, values in PLAN.tuning_grid(head).items())
    return f"{common} --grid {grid}"


rule tune_method:
    input:
        unpack(tune_inputs),
    output:
        best=f"{R}/{{dataset}}/{{method}}/tuning/best.yaml",
        scores=f"{R}/{{dataset}}/{{method}}/tuning/tune.csv",
        cache=temp(directory(f"{R}/{{dataset}}/{{method}}/tuning/cache")),
    params:
        options=tune_params,
        root=dataset_root,
        out=f"{R}/{{dataset}}/{{method}}/tuning",
    log:
        f"{R}/logs/tune_method/{{dataset}}_{{method}}.log",
    benchmark:
        f"{R}/benchmarks/tune_method/{{dataset}}_{{method}}.tsv"
    threads: THREADS["train"]
    resources:
        mem_mb=minutes(4000, 32000),
        runtime=minutes(20, 12 * 60),
        gpu=GPU,
    shell:
        "fastsegm tune {params.options} --model {input.model} --dataset {wildcards.dataset}"
        " --root {params.root} --train-split {input.train} --val-split {input.val}"
        " --config {input.settings} --out {params.out} --threads {threads} " + DEVICE + " > {log} 2>&1"


def train_options(run):
    """The flags of `fastsegm train` that the variant sets."""
    n_B = PLAN.benchmark_n_B(run.dataset, run.method)
    if run.variant == "no_shuffle":
        return f"--no-stage2-shuffle --variant no_shuffle --n-b {n_B}"
    if run.variant in ("random_init", "depth_masks"):
        return f"--variant {run.variant} --n-b {n_B}"
    return ""


# One rule per (dataset, method, variant): its model files are named in its output, so deleting
# one re-runs exactly this training and what reads it.
# The depth_masks variant trains on the dataset's depth-mask copy (the same split lines) and is
# predicted and scored on the dataset itself, against the true masks.
for _group in PLAN.training_groups():
    _run = _group[0]
    if _run.kind != "protocol" or _run.variant in ("incremental", "stream"):
        continue
    _entry = PLAN.methods[_run.method]
    _folder = PLAN.folder(_run.dataset, _run.method, _run.variant, "{trial}")
    _tag = f"{_run.dataset}_{_run.method}_{_run.variant}"
    _depth = _run.variant == "depth_masks"

    rule:
        name:
            f"train_method_{_tag}"
        input:
            model=PLAN.random_init_model if _run.variant == "random_init" else PLAN.feature_model,
            train=split_file(_run.dataset, "train"),
            settings=PLAN.settings_file(_run.dataset, _run.method),
            tuned=tuned_config(_run.dataset, _run.method),
            depth=[PLAN.depth_root(_run.dataset)] if _depth else [],
        output:
            models=[f"{_folder}/models/{stem}.pt" for stem in _run.models],
            index=f"{_folder}/models/models.json",
            timing=f"{_folder}/models/timing.csv",
            cache=temp(directory(f"{_folder}/cache")),
        params:
            protocol=_entry["protocol"],
            method=_run.method,
            head=PLAN.head(_run.method),
            dataset=_run.dataset,
            root=PLAN.depth_root(_run.dataset) if _depth else PLAN.dataset_root(_run.dataset),
            configs=lambda wildcards, input: " ".join(f"--config {c}" for c in [input.settings, *input.tuned]),
            seed=lambda wildcards: PLAN.seed(int(wildcards.trial)),
            options=train_options(_run),
            out=f"{_folder}/models",
        log:
            f"{R}/logs/train_method/{_tag}_trial{{trial}}.log",
        benchmark:
            f"{R}/benchmarks/train_method/{_tag}_trial{{trial}}.tsv"
        threads: THREADS["train"]
        resources:
            mem_mb=minutes(4000, 64000),
            runtime=minutes(20, 6 * 60),
            gpu=GPU,
        shell:
            "fastsegm train --protocol {params.protocol} --method {params.method} --head {params.head}"
            " --model {input.model} --dataset {params.dataset} --root {params.root} --train-split {input.train}"
            " {params.configs} --trial {wildcards.trial} --seed {params.seed} --run " + RUN +
            " {params.options} --out {params.out} --cache {output.cache} --threads {threads} " + DEVICE +
            " > {log} 2>&1"


# The incremental variant: the method taught object by object (`fastsegm incremental`), scored
# after each object on the test images of the objects seen so far (incremental.csv, the report's
# curve); its final model is predicted and scored like the batch one's (claim 7).
for _group in PLAN.training_groups():
    _run = _group[0]
    if _run.variant != "incremental":
        continue
    _folder = PLAN.folder(_run.dataset, _run.method, _run.variant, "{trial}")
    _tag = f"{_run.dataset}_{_run.method}_{_run.variant}"

    rule:
        name:
            f"teach_incrementally_{_tag}"
        input:
            model=PLAN.feature_model,
            train=split_file(_run.dataset, "train"),
            test=split_file(_run.dataset, "test"),
            settings=PLAN.settings_file(_run.dataset, _run.method),
            tuned=tuned_config(_run.dataset, _run.method),
        output:
            models=[f"{_folder}/models/{stem}.pt" for stem in _run.models],
            index=f"{_folder}/models/models.json",
            timing=f"{_folder}/models/timing.csv",
            steps=f"{_folder}/models/incremental.csv",
            false_positives=f"{_folder}/models/false_positives.csv",
            state=temp(directory(f"{_folder}/state")),
        params:
            method=_run.method,
            head=PLAN.head(_run.method),
            dataset=_run.dataset,
            root=PLAN.dataset_root(_run.dataset),
            configs=lambda wildcards, input: " ".join(f"--config {c}" for c in [input.settings, *input.tuned]),
            seed=lambda wildcards: PLAN.seed(int(wildcards.trial)),
            n_B=PLAN.benchmark_n_B(_run.dataset, _run.method),
            out=f"{_folder}/models",
        log:
            f"{R}/logs/teach_incrementally/{_tag}_trial{{trial}}.log",
        benchmark:
            f"{R}/benchmarks/teach_incrementally/{_tag}_trial{{trial}}.tsv"
        threads: THREADS["train"]
        resources:
            mem_mb=minutes(4000, 64000),
            runtime=minutes(30, 12 * 60),
            gpu=GPU,
        shell:
            "fastsegm incremental --method {params.method} --variant incremental --head {params.head}"
            " --model {input.model} --dataset {params.dataset} --root {params.root} --train-split {input.train}"
            " --test-split {input.test} {params.configs} --n-b {params.n_B} --trial {wildcards.trial}"
            " --seed {params.seed} --run " + RUN + " --out {params.out} --state {output.state}"
            " --threads {threads} " + DEVICE + " > {log} 2>&1"


# The stream variant: the training split delivered at `stream.rate_fps` (`fastsegm stream`), the
# features extracted while the frames arrive, the modules fitted when the stream ends; stream.json
# holds the time from the last frame to a ready model (the stream table and claim 5), and the
# model is predicted and scored like every other.
for _group in PLAN.training_groups():
    _run = _group[0]
    if _run.variant != "stream":
        continue
    _folder = PLAN.folder(_run.dataset, _run.method, _run.variant, "{trial}")
    _tag = f"{_run.dataset}_{_run.method}_{_run.variant}"
    _stream = SETTINGS["stream"]

    rule:
        name:
            f"train_from_stream_{_tag}"
        input:
            model=PLAN.feature_model,
            train=split_file(_run.dataset, "train"),
            settings=PLAN.settings_file(_run.dataset, _run.method),
            tuned=tuned_config(_run.dataset, _run.method),
        output:
            models=[f"{_folder}/models/{stem}.pt" for stem in _run.models],
            index=f"{_folder}/models/models.json",
            timing=f"{_folder}/models/timing.csv",
            report=f"{_folder}/models/stream.json",
        params:
            method=_run.method,
            head=PLAN.head(_run.method),
            dataset=_run.dataset,
            root=PLAN.dataset_root(_run.dataset),
            configs=lambda wildcards, input: " ".join(f"--config {c}" for c in [input.settings, *input.tuned]),
            seed=lambda wildcards: PLAN.seed(int(wildcards.trial)),
            rate="max" if _stream["rate_fps"] is None else format_float_list([_stream["rate_fps"]]),
            n_B=_stream["n_B"],
            queue=_stream["queue"],
            out=f"{_folder}/models",
        log:
            f"{R}/logs/train_from_stream/{_tag}_trial{{trial}}.log",
        benchmark:
            f"{R}/benchmarks/train_from_stream/{_tag}_trial{{trial}}.tsv"
        threads: THREADS["train"]
        resources:
            mem_mb=minutes(4000, 64000),
            runtime=minutes(20, 6 * 60),
            gpu=GPU,
        shell:
            "fastsegm stream --method {params.method} --variant stream --head {params.head}"
            " --model {input.model} --dataset {params.dataset} --root {params.root} --train-split {input.train}"
            " {params.configs} --rate {params.rate} --queue {params.queue} --n-b {params.n_B}"
            " --trial {wildcards.trial} --seed {params.seed} --run " + RUN + " --out {params.out}"
            " --threads {threads} " + DEVICE + " > {log} 2>&1"
