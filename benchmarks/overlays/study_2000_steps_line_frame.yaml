# The budget point with the heads regressing along the reference line
# (reports/study-2000-steps-line-frame/; model.trajectory_frame, cafe_ad/model/line_frame.py).
#   .venv/bin/python benchmarks/study.py --workdir /tmp/cafe-ad-study-line --seeds 0 1 \
#       --overlay benchmarks/overlays/study_2000_steps_line_frame.yaml \
#       --publish reports/study-2000-steps-line-frame
train:
  limit_train_batches: 1000  # 2 epochs x 1000 = 2,000 optimiser steps of 4 anchors a model
model:
  trajectory_frame: reference_line
