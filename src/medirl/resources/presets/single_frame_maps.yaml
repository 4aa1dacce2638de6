# Training preset for one-frame, map-only data: photographs with a fixation map each and no fixation
# order (deng2016 declares it; medirl.data.datasets.PRESETS). `medirl train` lays it beneath --config and
# --set; configs/benchmark/deng2016.yaml names it, so the benchmark's cross-validation measures exactly
# what `medirl train` trains. Every value was measured on the 5-fold cross-validation of the 50
# development photographs (docs/results.md, "Defaults for one-frame, map-only data"); configs/medirl.yaml
# keeps the paper's values for video.
data:
  map_source: fixations
  # training for use: every photograph but a validation part (there is no test part)
  split_fractions: [0.9, 0.1, 0.0]
perception:
  # a photograph's detail needs more pixels than a 144x256 video frame, at the photographs' 4:3 aspect;
  # all 112 channels of the backbone's stride-16 stage (no averaging of channel groups)
  input_height: 384
  input_width: 512
  x_channels: 112
  # a 24x30 patch grid, about the backbone's stride-16 map at 384x512 (24x32): NSS and s-AUC better than 12x15
  # on each of 5 seeds (paired NSS +0.087, s-AUC +0.018), CC and KLD on 4 of 5; 36x45 is worse
  # (docs/results.md, "The photographs' levers")
  grid_rows: 24
  grid_cols: 30
  # no peripheral blur: the drivers looked at each photograph for 10 s, and their map pools all of their
  # fixations, so the state is the sharp photograph (L = H, and the encoder runs the backbone once)
  blur_factor: 0.0
maps:
  sequence_length: 1
model:
  # the map is the expected stays of rollouts that start in any cell (not only at the centre)
  map_start: uniform
  # the training photographs' mean map as a side map of the reward net (the centre and road prior)
  prior_map: true
  # wider first layers of the reward net (the paper's 52, 34, 20, 20 underfit these maps)
  conv_channels: [128, 64, 64, 32]
irl:
  # three decisions: the map is the stays of short rollouts from every cell, sharp where the reward
  # is high (a 30-step rollout drifts its mass toward the centre: CC 0.853 against 0.873 at 3)
  horizon: 3
predict:
  fixations_per_frame: 1
  # the bilinear upsampling of the grid already smooths by about a cell; on the 12x15 grid 12 px more on a
  # 1024-px photograph (the ground truth's own sigma is 30) scored better than 30 on every metric, and 6 or 2
  # the same as 12 to the third digit; the 24x30 grid was measured at 6
  sigma_px: 6.0
  # test-time flip: the map is the mean of the photograph's and its mirror image's (mirrored back); CC and
  # NSS better on each of 5 seeds, KLD on 4 of 5 (docs/results.md, "The photographs' levers")
  mirror_average: true
train:
  epochs: 12
  sampling: all
  batch_sequences: 8
  losses: [visitation]
  augment_flip: true
  # one teacher cell: the training state holds no sharp cell chosen from the map (the predictor's has none)
  map_teacher_fixations: 1
  schedule: {lr_start: 0.001, lr_peak: 0.001, warmup_epochs: 0, decay_factor: 1.0}
