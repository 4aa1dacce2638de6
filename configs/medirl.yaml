# medirl defaults: the paper's values (Baee et al., ICCV 2021, Sec. 5 and supplementary).
# Every key here is validated; an unknown key is an error naming it and this file.
seed: 0
perception:
  input_height: 144
  input_width: 256
  grid_rows: 12
  grid_cols: 15
irl:
  horizon: 30
  discount: 0.98
model:
  conv_channels: [52, 34, 20, 20]
  fovea_radius: 1.0
maps:
  important_kl: 0.89
  sequence_length: 6
train:
  epochs: 36
  batch_sequences: 20
