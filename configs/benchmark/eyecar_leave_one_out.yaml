# The supplementary's EyeCar protocol (Baee et al. 2021): leave-one-video-out cross-validation, per driving
# task. Each fold trains on every EyeCar video but one (10 % of them for validation) and scores the one left
# out; the tables pool the folds, so every video is scored once. The paper's row
# "MEDIRL [leave-one-video-out on eyecar]" (configs/published/baee2021.csv) stands beside ours.
# Needs your copy: $MEDIRL_EYECAR_ROOT with $MEDIRL_EYECAR_FRAMES (or --root eyecar=PATH).
#   medirl benchmark --config configs/benchmark/eyecar_leave_one_out.yaml --out runs/eyecar_loo [--dry-run]
name: eyecar_leave_one_out
description: "EyeCar, leave-one-video-out cross-validation (Baee et al. 2021, supplementary)"
published: ../published/baee2021.csv
# the file holds the whole paper: values of datasets not tested here are skipped and counted in the plan
published_other_datasets: skip
cross_validation: {leave_one_out: true, seed: 0, val_fraction: 0.1}
train:
  - &data
    name: eyecar
    root_env: MEDIRL_EYECAR_ROOT
    options: {frames: "${MEDIRL_EYECAR_FRAMES}"}
test:
  - <<: *data
    split: test
models:
  - {name: medirl, kind: medirl}
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
metrics: [CC, sAUC, KLD]
group_by: [task]
frames: important
