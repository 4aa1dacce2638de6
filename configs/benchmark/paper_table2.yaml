# The paper's Table 2 (Baee et al. 2021): MEDIRL trained on the BDD-A train set, tested on the test sets of
# DR(eye)VE, BDD-A and DADA-2000, per driving task (lane keeping / merging in / braking), CC, s-AUC, KLD.
# OUT/tables/<test>_vs_published.* set the paper's six rows (Multi-branch, HWS, SAM-ResNet, SAM-VGG,
# TASED-NET, MEDIRL; configs/published/baee2021.csv) beside ours. Frames without a task label get the
# encoder's f_task(lane change, traffic signal) (column task_source of frames.csv; the table notes count them).
# Needs your copies: $MEDIRL_BDDA_ROOT, $MEDIRL_DREYEVE_ROOT, $MEDIRL_DADA2000_ROOT (or --root LABEL=PATH).
#   medirl benchmark --config configs/benchmark/paper_table2.yaml --out runs/paper_table2 [--dry-run]
# The paper selects events before splitting (docs/data.md, "Events before splitting"). To do the same, add
# to a dataset line: events: {select: full_stops} (DR(eye)VE, BDD-A: from their speed or scout_annotations),
# or events: {select: rear_end, categories: [...]} (DADA-2000: its rear-end categories, from its own table).
name: paper_table2
description: "Baee et al. 2021, Table 2: trained on BDD-A, tested on DR(eye)VE, BDD-A and DADA-2000 per driving task"
published: ../published/baee2021.csv
# the file holds the whole paper: values of datasets not tested here are skipped and counted in the plan
published_other_datasets: skip
train:
  - {name: bdda, root_env: MEDIRL_BDDA_ROOT}
test:
  - {name: dreyeve, root_env: MEDIRL_DREYEVE_ROOT, split: test}
  - {name: bdda, root_env: MEDIRL_BDDA_ROOT, split: test}
  - {name: dada2000, root_env: MEDIRL_DADA2000_ROOT, split: test}
models:
  - {name: medirl, kind: medirl}
  # the supervised readout of the same features, net and splits (medirl.model.readout)
  - {name: readout, kind: readout}
  - {name: center_bias, kind: baseline, baseline: centre_bias}
  - {name: mean_map, kind: baseline}
metrics: [CC, sAUC, KLD]
group_by: [task]
frames: important
