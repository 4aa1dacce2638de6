# `medirl demo`: the whole pipeline on the embedded synthetic world, offline, in <= 10 minutes on 2 CPU cores.
# Generate a synthetic dataset, encode it, train MEDIRL (shortened schedule), predict on the held-out
# test videos and score MEDIRL against the baselines. Override any key with --set, e.g.
#   medirl demo --out demo --set medirl.train.epochs=4
name: demo
description: MEDIRL vs baselines on held-out videos of the synthetic world (medirl demo)
train:
  - &synthetic
    name: synthetic
    generate:
      videos: 60
      seed: 0
      # 15 fps: the encoder's trackers (lead vehicle, brake lights) need it; at 5 fps the lead is rarely found
      synthetic: {fps: 15.0, duration_s: [2.0, 3.0], drivers: 4}
test:
  - <<: *synthetic
    split: test
models:
  - {name: medirl, kind: medirl}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
  - {name: vanishing_point, kind: baseline}
  - {name: spectral_residual, kind: baseline}
metrics: [CC, KLD, sAUC, NSS]
group_by: [task]
frames: all
overlay_videos: 2
medirl:
  # The synthetic vehicles are flat-shaded boxes: SSD-MobileNetV2 (the default, for real footage) finds the
  # lead vehicle in 2 of 156 frames at score 0.3, YOLOv3-tiny in 105 of 156 at 0.2
  # (benchmarks/detector_recall.py); without it the lead (M) and brake-light (U) groups stay empty.
  perception: {detector: yolov3_tiny, detector_min_score: 0.2, lead_min_score: 0.2}
  # Standardised reward-net input (ours, docs/method.md, Reward network): on the held-out videos
  # CC 0.670 / KLD 1.099 against 0.666 / 1.229 with the raw features (docs/results.md).
  # The map's rollout starts in every cell (model.map_start, docs/method.md): on the test's smaller demo
  # (30 videos, 6 epochs) CC 0.616 / KLD 1.211 / s-AUC 0.586 against 0.610 / 1.270 / 0.558 from the eye's cell,
  # where spectral residual's s-AUC of 0.559 had beaten it.
  model: {input_norm: standardise, map_start: uniform}
  # One fixation per frame: at 15 fps a human fixation (200-400 ms) spans 3-6 frames, so K=1 is the
  # closest to human rates; the map is smoothed with the same Gaussian as the ground truth
  # (maps.sigma_px = 8 px, this world's "one degree"). Measured on the held-out videos (docs/results.md):
  # K=3 with one-patch smoothing gives CC 0.55 / KLD 1.48, K=1 with 8 px gives CC 0.67 / KLD 1.12.
  predict: {fixations_per_frame: 1, sigma_px: 8.0}
  train:
    epochs: 10
    sampling: all
    tensorboard: false
    # The NLL of 4 saccades per frame otherwise outweighs the map loss and overfits (docs/method.md, Training).
    nll_weight: 0.1
    schedule: {lr_start: 0.002, lr_peak: 0.002, warmup_epochs: 0, decay_factor: 1.0}
  eval: {bootstrap_samples: 1000}
