# DADA-2000 (Fang et al.): the published train/val/test files.
# The paper's protocol (Sec. 5): train on the train split (val for model selection), score the test split on the
# important frames (KL(frame || video mean) >= 0.89), per driving task, CC / s-AUC / KLD (Table 2), with the
# paper's training schedule (configs/medirl.yaml defaults: 36 epochs, Adam, warm-up then step decay).
# Needs your copy of the data: $MEDIRL_DADA2000_ROOT, or --root dada2000=PATH.
#   medirl benchmark --config configs/benchmark/dada2000.yaml --out runs/dada2000 [--dry-run]
# Switches: frames: all (score every frame), medirl.data.split_rule: random, medirl.maps.exclude_irrelevant: true.
name: dada2000
description: "DADA-2000 (Fang et al.): the published train/val/test files"
train:
  - &data
    name: dada2000
    root_env: MEDIRL_DADA2000_ROOT
    options: {}
test:
  - <<: *data
    split: test
models:
  - {name: medirl, kind: medirl}
  # the supervised readout of the same features, net and splits (medirl.model.readout)
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
  - {name: vanishing_point, kind: baseline}
  - {name: spectral_residual, kind: baseline}
metrics: [CC, sAUC, KLD]
group_by: [task, weather, time_of_day]
frames: important
