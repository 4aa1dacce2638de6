# EyeCar (Baee et al. 2021): 70/10/20 per driving task (paper Sec. 5); frames are the user's (option frames).
# The paper's protocol (Sec. 5): train on the train split (val for model selection), score the test split on the
# important frames (KL(frame || video mean) >= 0.89), per driving task, CC / s-AUC / KLD (Table 2), with the
# paper's training schedule (configs/medirl.yaml defaults: 36 epochs, Adam, warm-up then step decay).
# Needs your copy of the data: $MEDIRL_EYECAR_ROOT (or --root eyecar=PATH) and the stimuli frames in $MEDIRL_EYECAR_FRAMES.
#   medirl benchmark --config configs/benchmark/eyecar.yaml --out runs/eyecar [--dry-run]
# Switches: frames: all (score every frame), medirl.data.split_rule: random, medirl.maps.exclude_irrelevant: true.
name: eyecar
description: "EyeCar (Baee et al. 2021): 70/10/20 per driving task (paper Sec. 5); frames are the user's (option frames)"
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
  # the supervised readout of the same features, net and splits (medirl.model.readout)
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
  - {name: vanishing_point, kind: baseline}
  - {name: spectral_residual, kind: baseline}
metrics: [CC, sAUC, KLD]
group_by: [task, weather, time_of_day]
frames: important
