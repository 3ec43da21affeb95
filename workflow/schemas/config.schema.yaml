$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the fastsegm workflow (defaults are those of the tiny scale).
type: object
properties:
  run:
    type: string
    description: Name of the run; outputs go to results/{run}/ and paper_figures/{run}/.
    default: tiny
  synthetic:
    type: object
    description: Write the synthetic datasets with `fastsegm synth` instead of reading real data.
    properties:
      enabled: {type: boolean, default: true, description: Use synthetic datasets.}
      scale: {type: string, enum: [micro, tiny], default: tiny, description: Size of the synthetic sets.}
      seed: {type: integer, default: 0, description: Seed of the generator (deterministic output).}
    default: {}
  target_datasets:
    type: array
    items: {type: string}
    description: TARGET-TASK manifest names (data_manifests/<name>.yaml) to run.
    default: [synth_ycbv, synth_ho3d]
  feature_dataset:
    type: string
    description: FEATURE-TASK manifest name used for pre-training.
    default: synth_feature
  datasets:
    type: object
    description: "Per-dataset settings for real data, e.g. {ycbv: {root: /data/ycbv}}."
    additionalProperties:
      type: object
      properties:
        root: {type: string, description: Dataset root folder.}
        keyframes: {type: string, description: YCB-Video keyframe list (image_sets/keyframe.txt).}
        val_list: {type: string, description: A published validation list to use instead of the seeded draw.}
      required: [root]
    default: {}
required: [run]
