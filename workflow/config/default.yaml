# Tiny scale: the embedded default. Synthetic datasets in the real formats, written by the DAG.
# Every key is described (with its default) in workflow/schemas/config.schema.yaml.

# Name of the run: everything goes under results/{run}/ and paper_figures/{run}/.
run: tiny

# Synthetic data: the scale of `fastsegm synth` (micro for tests, tiny for the default report) and
# its seed. Set `synthetic.enabled: false` and give `datasets.<name>.root` for real data.
synthetic:
  enabled: true
  scale: tiny
  seed: 0

# The TARGET-TASKs to run, by manifest name (data_manifests/<name>.yaml).
target_datasets: [synth_ycbv, synth_ho3d]

# The FEATURE-TASK the Mask R-CNN is pre-trained on (tiny scale: in the DAG).
feature_dataset: synth_feature
