# PLUTO's own trajectory frame at the study's budget (reports/study-2000-steps/: the heads
# regress ego-frame coordinates; the study profile regresses along the reference line).
#   .venv/bin/python benchmarks/study.py --workdir /tmp/cafe-ad-study-ego --seeds 0 1 --jobs 2 \
#       --overlay benchmarks/overlays/study_2000_steps.yaml --publish reports/study-2000-steps
train:
  limit_train_batches: 1000  # 2 epochs x 1000 = 2,000 optimiser steps of 4 anchors a model (as the profile)
model:
  trajectory_frame: ego
