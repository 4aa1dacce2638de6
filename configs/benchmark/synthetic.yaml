# The synthetic world at CI size (runs here in CI: `medirl benchmark --config configs/benchmark/synthetic.yaml --out DIR`).
# MEDIRL is trained on the train/val videos of a generated synthetic dataset and scored with the
# baselines on its held-out test videos, per driving task (Table 2 layout) and by weather / time of day.
name: synthetic
description: MEDIRL vs baselines on held-out videos of the generated synthetic world (CI size)
train:
  - &synthetic
    name: synthetic
    generate:
      videos: 18
      seed: 0
      # 15 fps: the encoder's trackers (lead vehicle, brake lights) need it; at 5 fps the lead is rarely found
      synthetic: {fps: 15.0, duration_s: [2.0, 3.0], drivers: 4}
test:
  - <<: *synthetic
    split: test
models:
  - {name: medirl, kind: medirl}
  # the supervised readout of the same features, net and splits (medirl.model.readout)
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
  - {name: vanishing_point, kind: baseline}
  - {name: spectral_residual, kind: baseline}
  - {name: deng_blend, kind: baseline}
metrics: [CC, sAUC, KLD, NSS, SIM, F_beta, AUC_Judd]
group_by: [task, weather, time_of_day]
# short synthetic videos: score every frame with a map (the KL rule keeps few frames of 5 s videos)
frames: all
medirl:
  # The synthetic vehicles are flat-shaded boxes: SSD-MobileNetV2 (the default, for real footage) finds the
  # lead vehicle in 2 of 156 frames at score 0.3, YOLOv3-tiny in 105 of 156 at 0.2
  # (benchmarks/detector_recall.py); without it the lead (M) and brake-light (U) groups stay empty.
  perception: {detector: yolov3_tiny, detector_min_score: 0.2, lead_min_score: 0.2}
  maps: {sequence_length: 6}
  # as configs/demo.yaml: one fixation per 15 fps frame, smoothed like the ground truth (8 px)
  predict: {fixations_per_frame: 1, sigma_px: 8.0}
  train:
    epochs: 8
    sampling: all
    tensorboard: false
    nll_weight: 0.1
    schedule: {lr_start: 0.002, lr_peak: 0.002, warmup_epochs: 0, decay_factor: 1.0}
  eval: {bootstrap_samples: 1000}
