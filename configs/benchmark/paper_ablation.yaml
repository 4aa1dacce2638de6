# The paper's supplementary ablation table (Baee et al. 2021): MEDIRL trained on BDD-A with inputs masked to
# zero, tested on BDD-A and EyeCar, all tasks together, CC, KLD, F-beta. Run it with `medirl ablate`, which
# replaces the models by the paper's 11 rows (row01_global_image ... row11_full) and our brake-light check
# (medirl.experiments.ablation); OUT/tables/<test>_vs_published.* set the paper's rows "ablation N: ..."
# (configs/published/baee2021.csv) beside ours.
# Needs your copies: $MEDIRL_BDDA_ROOT, $MEDIRL_EYECAR_ROOT with $MEDIRL_EYECAR_FRAMES (or --root LABEL=PATH).
#   medirl ablate --config configs/benchmark/paper_ablation.yaml --out runs/paper_ablation [--seeds 3] [--dry-run]
# The paper selects events before splitting (docs/data.md, "Events before splitting"). To do the same, add
# to a dataset line: events: {select: full_stops} (DR(eye)VE, BDD-A: from their speed or scout_annotations),
# or events: {select: rear_end, categories: [...]} (DADA-2000: its rear-end categories, from its own table).
name: paper_ablation
description: "Baee et al. 2021, supplementary ablation: trained on BDD-A, tested on BDD-A and EyeCar"
published: ../published/baee2021.csv
# the file holds the whole paper: values of datasets not tested here are skipped and counted in the plan
published_other_datasets: skip
train:
  - {name: bdda, root_env: MEDIRL_BDDA_ROOT}
test:
  - {name: bdda, root_env: MEDIRL_BDDA_ROOT, split: test}
  - {name: eyecar, root_env: MEDIRL_EYECAR_ROOT, options: {frames: "${MEDIRL_EYECAR_FRAMES}"}, split: test}
models:
  - {name: medirl, kind: medirl}
metrics: [CC, KLD, F_beta]
group_by: [task]
frames: important
