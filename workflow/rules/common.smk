# Small helpers shared by the rules: paths and input functions (no logic beyond naming files).

RUN = config["run"]
SYNTHETIC = config["synthetic"]["enabled"]
ALL_DATASETS = [config["feature_dataset"]] + list(config["target_datasets"])


def dataset_root(name):
    """Where a dataset lives: written by `synth` at tiny/micro scale, else the configured root."""
    if SYNTHETIC:
        return f"results/{RUN}/data/{name}"
    return config["datasets"][name]["root"]


def root_of_dataset(wildcards):
    """Input function: the root folder of the dataset named by the `dataset` wildcard."""
    return dataset_root(wildcards.dataset)


def synth_marker(wildcards):
    """The synth rule's completion marker when the data are synthetic (nothing for real data)."""
    return [f"results/{RUN}/data/synth.done"] if SYNTHETIC else []


def split_options(wildcards):
    """Optional --keyframes / --val-list arguments of `fastsegm splits` for a real dataset."""
    settings = {} if SYNTHETIC else config["datasets"].get(wildcards.dataset, {})
    options = []
    if "keyframes" in settings:
        options += ["--keyframes", settings["keyframes"]]
    if "val_list" in settings:
        options += ["--val-list", settings["val_list"]]
    return " ".join(options)


def all_outputs():
    """What `rule all` builds: everything the stages implemented so far produce."""
    return expand(f"results/{RUN}/splits/{{dataset}}/train.txt", dataset=ALL_DATASETS)
