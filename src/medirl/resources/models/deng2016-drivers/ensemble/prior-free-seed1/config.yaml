seed: 0
data:
  dataset: deng2016
  root: /work/shared/data/deng2016-dev
  split_seed: 0
  split_rule: paper
  split_fractions:
  - 0.9
  - 0.1
  - 0.0
  options: {}
  events:
    select: none
    stopped_kmh: 1.0
    moving_kmh: 15.0
    min_stop_s: 1.0
    max_brake_s: 15.0
    hold_s: 1.0
    categories: []
  map_size:
  - 144
  - 256
  map_source: fixations
  gaze_source: auto
synthetic:
  height: 144
  width: 256
  fps: 15.0
  duration_s:
  - 5.0
  - 10.0
  tasks:
  - lane_keeping
  - merging_in
  - braking
  split:
  - 0.7
  - 0.1
  - 0.2
  drivers: 4
  night_prob: 0.25
  rain_prob: 0.25
  urban_prob: 0.5
  lanes:
  - 2
  - 4
  lane_width_m: 3.5
  fov_deg: 50.0
  camera_height_m: 1.4
  horizon:
  - 0.36
  - 0.48
  camera_pan: 0.06
  vp_drift_px: 8.0
  lead_prob: 0.85
  other_vehicles:
  - 1
  - 4
  cut_in_prob: 0.15
  brake_tap_prob: 0.3
  rain_streaks: 120
  noise_std: 2.0
  attention: {}
gaze:
  max_gap_fraction: 0.2
  outlier_std: 3.0
  max_abnormal_fraction: 0.4
  velocity_threshold_deg_s: 30.0
  method: ivt
  min_duration_s: 0.06
  merge_gap_s: 0.075
  merge_angle_deg: 0.5
  dispersion_deg: 1.0
  idt_min_duration_s: 0.1
  outlier_features:
  - x
  - y
  - duration
maps:
  important_kl: 0.89
  sequence_length: 1
  sequence_stride: null
  sigma_deg: 1.0
  sigma_px: 8.0
  sigma_unit: auto
  window:
  - 0
  - 0
  empty: zeros
  kl_eps: 2.2204e-16
  exclude_irrelevant: false
  irrelevant_split: train
  irrelevant_classes: []
  max_irrelevant_fraction: 0.4
  cache_dir: null
perception:
  input_height: 384
  input_width: 512
  grid_rows: 24
  grid_cols: 30
  lanes:
    horizon_prior: 0.45
    roi_top_margin: 0.04
    canny_low: 50
    canny_high: 150
    hough_threshold: 12
    hough_min_length: 0.04
    hough_max_gap: 0.06
    min_abs_slope: 0.3
    vp_tol: 0.04
    vp_gate: 0.06
    vp_smoothing: 0.7
    cluster_tol: 0.08
    smoothing: 0.35
    jump_tol: 0.25
    width_tol: 0.3
    max_missing: 10
    missing_decay: 0.8
    prior_lane_width: 0.8
    lane_change_window: 5
    lane_change_speed: 0.015
    lane_change_net: 1.0
    lane_change_hold: 0
  brake_lights:
    red_hue_low: 10
    red_hue_high: 160
    min_saturation: 100
    min_value: 100
    anomaly_k: 3.0
    std_floor: 12.0
    bright_value: 200
    running_rate: 0.2
    min_area: 0.01
    min_box_px: 24
    min_pixels: 2
  depth:
    vehicle_min_score: 0.3
  lead_min_score: 0.3
  signal_min_score: 0.4
  backbone: efficientnet_lite0
  backbone_layer: null
  backbone_weights: null
  x_channels: 112
  roi_bins: 2
  z_lambda: 1.2
  detector: ssd_mobilenet_v2
  detector_weights: null
  detector_input: null
  detector_min_score: 0.3
  keyframe_interval: 4
  depth_backend: flat_road
  depth_weights: null
  pretrained: true
  blur_factor: 0.0
  batch_size: 8
  runtime: auto
  device: cpu
  cache_dtype: float16
irl:
  horizon: 5
  discount: 0.98
  demo:
    rows: 10
    cols: 10
    horizon: 20
    discount: 1.0
    num_demos: 200
    reward_scale: 1.0
    losses:
    - nll
    - visitation
    lr: 0.1
    max_steps: 3000
    tolerance: 0.02
    log_every: 25
model:
  kind: medirl
  conv_channels:
  - 128
  - 64
  - 64
  - 32
  kernel_size: 3
  fovea_radius: 1.0
  carry: state
  acuity_memory: 0.5
  input_norm: none
  use_speed: true
  use_task: true
  speed_features: 4
  speed_scale_kmh: 100.0
  coord_maps: true
  map_start: uniform
  prior_map: false
  disabled_groups: []
predict:
  fixations_per_frame: 1
  mode: sample
  fixation_rule: map
  fixation_temperature: 0.25
  dwell: durations
  fixation_point: peak
  mirror_average: true
  map_power: 1.0
  prior_free_weight: null
  seed: 0
  start: previous
  ior_factor: 0.0
  ior_window: 3
  ior_recovery: 0.5
  sigma_px: 6.0
  threads: 1
  map_size: auto
  overlay_width: 640
  live_drop_frames: true
  write_png: true
  write_video: true
  overlay_fps: 10.0
train:
  epochs: 12
  batch_sequences: 8
  seed: 1
  beta1: 0.9
  beta2: 0.99
  weight_decay: 0.0
  schedule:
    lr_start: 0.001
    lr_peak: 0.001
    warmup_epochs: 0
    decay_factor: 1.0
    decay_every: 3
  early_stopping_patience: null
  sampling: all
  losses:
  - visitation
  map_loss: kl
  nll_weight: 1.0
  visitation_weight: 1.0
  max_fixations_per_frame: 4
  map_teacher: top
  map_teacher_fixations: 1
  augment_flip: true
  start: previous
  val_map_size:
  - 72
  - 128
  val_max_sequences: null
  best_metric: KLD
  max_batches_per_epoch: null
  device: auto
  threads: null
  sync_batchnorm: true
  tensorboard: true
  dist_timeout_min: 120.0
eval:
  seed: 0
  f_beta_squared: 1.0
  f_beta_gt_threshold: null
  auc_borji_splits: 100
  sauc_variant: exact
  sauc_splits: 100
  centre_bias_sigma:
  - 0.2
  - 0.2
  vp_sigma:
  - 0.1
  - 0.1
  blend_alpha: 0.5
  bootstrap_samples: 1000
  ci_level: 0.95
