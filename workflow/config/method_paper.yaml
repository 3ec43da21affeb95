# The method's settings at paper scale (SPEC.md s2-s6, the authors' config), read by
# `fastsegm train --config` and `fastsegm tune --config`. Schema: fastsegm/protocols/method_config.py
# (defaults < datasets.<D>.all < datasets.<D>.<protocol>; mappings merge, lists replace).
# These sigma / lambda values were cross-validated by the authors for R-50-C4 on COCO; another
# backbone (the torchvision R-50-FPN preset) needs `fastsegm tune` on the validation split.

# The protocols the workflow runs on every target dataset.
protocols: [ours, ours_serial, oos]

defaults:
  # Minibootstrap batch size (Alg. 1): negatives per batch and classifier.
  BS: 2000
  # The n_B sweep of the trade-off curves (Fig. 6, 7: Ours at n_B = 2..15); one extraction at the
  # largest n_B serves every value (sampling without replacement, SPEC.md s2).
  n_B: [2, 4, 6, 8, 10, 12, 15]
  extraction:
    r: 0.3              # fraction of the mask pixels kept per instance for F_s
    float16: true       # cache storage dtype (halves the cache; features stay finite)
    shard_size: 250     # images per cache shard (an interrupted pass resumes after the last one)
    batch_size: 1       # images per forward pass (the authors' extraction runs one at a time)
  heads:
    # Nystrom centres (SPEC.md s3); sigma / lambda are set per dataset and protocol below.
    rpn: {M: 1000}
    detection: {M: 1000}
    segmentation: {M: 500}

datasets:
  ycbv:
    ours:
      benchmark_n_B: 10           # Tab. I, III, V
      heads:
        rpn: {lambda: 1.0e-3, sigma: 50}
        detection: {lambda: 1.0e-5, sigma: 15}
        segmentation: {lambda: 1.0e-6, sigma: 10}
    ours_serial:
      n_B: [8]                    # Serial is run at its benchmark n_B only (Tab. V)
      benchmark_n_B: 8
      heads:
        rpn: {lambda: 1.0e-3, sigma: 50}
        detection: {lambda: 1.0e-5, sigma: 10}
        segmentation: {lambda: 1.0e-7, sigma: 25}
    oos:
      n_B: [15]                   # O-OS (the 2021 method) at its benchmark n_B (Tab. III)
      benchmark_n_B: 15
      heads:
        detection: {lambda: 1.0e-5, sigma: 15}
        segmentation: {lambda: 1.0e-6, sigma: 10}
  ho3d:
    ours:
      benchmark_n_B: 12           # Tab. II, IV, VI
      heads:
        rpn: {lambda: 1.0e-4, sigma: 25}
        detection: {lambda: 1.0e-4, sigma: 15}
        segmentation: {lambda: 1.0e-5, sigma: 5}
    ours_serial:
      n_B: [7]
      benchmark_n_B: 7
      heads:
        rpn: {lambda: 1.0e-4, sigma: 25}
        detection: {lambda: 1.0e-4, sigma: 15}
        segmentation: {lambda: 1.0e-5, sigma: 5}
    oos:
      n_B: [15]
      benchmark_n_B: 15
      heads:
        detection: {lambda: 1.0e-5, sigma: 25}
        segmentation: {lambda: 1.0e-6, sigma: 20}
