# The paper's Table 3 (Baee et al. 2021): MEDIRL trained on each of DR(eye)VE, BDD-A and DADA-2000, tested on
# EyeCar, per driving task, CC, s-AUC, KLD. cross_dataset: OUT/tables/cross_dataset.* has one row per training
# dataset; OUT/tables/eyecar_vs_published.* sets the paper's rows "<model> [trained on X]"
# (configs/published/baee2021.csv) beside ours, whose rows are medirl@<train dataset>.
# Needs your copies: $MEDIRL_DREYEVE_ROOT, $MEDIRL_BDDA_ROOT, $MEDIRL_DADA2000_ROOT, $MEDIRL_EYECAR_ROOT with
# $MEDIRL_EYECAR_FRAMES (or --root LABEL=PATH).
#   medirl benchmark --config configs/benchmark/paper_table3.yaml --out runs/paper_table3 [--dry-run]
# The paper selects events before splitting (docs/data.md, "Events before splitting"). To do the same, add
# to a dataset line: events: {select: full_stops} (DR(eye)VE, BDD-A: from their speed or scout_annotations),
# or events: {select: rear_end, categories: [...]} (DADA-2000: its rear-end categories, from its own table).
name: paper_table3
description: "Baee et al. 2021, Table 3: trained on DR(eye)VE, BDD-A or DADA-2000, tested on EyeCar per driving task"
published: ../published/baee2021.csv
# the file holds the whole paper: values of datasets not tested here are skipped and counted in the plan
published_other_datasets: skip
cross_dataset: true
train:
  - {name: dreyeve, root_env: MEDIRL_DREYEVE_ROOT}
  - {name: bdda, root_env: MEDIRL_BDDA_ROOT}
  - {name: dada2000, root_env: MEDIRL_DADA2000_ROOT}
test:
  - {name: eyecar, root_env: MEDIRL_EYECAR_ROOT, options: {frames: "${MEDIRL_EYECAR_FRAMES}"}, split: test}
models:
  - {name: medirl, kind: medirl}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
metrics: [CC, sAUC, KLD]
group_by: [task]
frames: important
