# The study's budget point (reports/study-2000-steps/): 4x the training of profiles/study.yaml.
#   .venv/bin/python benchmarks/study.py --workdir /tmp/cafe-ad-study-2000 --seeds 0 1 \
#       --overlay benchmarks/overlays/study_2000_steps.yaml --publish reports/study-2000-steps
train:
  limit_train_batches: 1000  # 2 epochs x 1000 = 2,000 optimiser steps of 4 anchors a model
