# The real traffic photographs of Deng et al. 2016 (../shared/data/deng2016-dev): one frame per "video",
# map-only demonstrations (drivers' top-down fixations). 70/10/20 split by image (seeded): MEDIRL is trained on
# the train part, validated on val, and scored with the baselines on the test part. No driving task is known
# for these images, so the table has the overall block only.
#   medirl benchmark --config configs/benchmark/deng2016.yaml --out runs/deng2016
# Root: $MEDIRL_DENG2016_ROOT, else ../shared/data/deng2016-dev next to the repository, or --root deng2016=PATH.
name: deng2016
description: MEDIRL vs baselines on held-out real traffic photographs (Deng et al. 2016, drivers' fixations)
train:
  - &deng
    name: deng2016
    root: ../../../shared/data/deng2016-dev
    root_env: MEDIRL_DENG2016_ROOT
    options: {observers: drivers}
test:
  - <<: *deng
    split: test
models:
  - {name: medirl, kind: medirl}
  # the supervised readout of the same features, the same net and the same folds (medirl.model.readout)
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
  - {name: vanishing_point, kind: baseline}
  - {name: spectral_residual, kind: baseline}
  - {name: deng_blend, kind: baseline}
metrics: [CC, sAUC, KLD, NSS, SIM, F_beta, AUC_Judd]
group_by: [task]
frames: all
# 5-fold cross-validation by image: every photograph is scored once, by the fold model that did not see it
cross_validation: {folds: 5, seed: 0}
medirl:
  data: {map_source: fixations}
  maps: {sequence_length: 1}
  train:
    epochs: 12
    sampling: all
    batch_sequences: 8
    schedule: {lr_start: 0.001, lr_peak: 0.001, warmup_epochs: 0, decay_factor: 1.0}
