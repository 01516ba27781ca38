# The curation comparison on the study's world and budget (benchmarks/curation_study.py: make
# curation-study). Each strategy's training split holds 8,000 scenarios of the ~22,700 the train
# logs hold (the study's 2,000 steps of 4 anchors draw 8,000 samples, two epochs of 4,000 from
# fresh permutations: about one pass of a split); pluto and cafe are trained on each with the study's steps and seed 0 and evaluated on
# its Test14-random, Test14-hard and stationary set (CLS-NR, without post-processing). type_cap's split is written and described
# but not trained (time: its two trainings and evaluations are ~35 min of the 2 cores); not
# `hard`: its proxy would simulate a pool of training scenarios with PDM-Closed (~11 CPU s each
# here) on top of the trainings.
curate:
  strategies: [uniform, dedup, balanced, type_cap]
  size: 8000
  type_cap: 300           # at most 300 a type: the common types are cut, the rare ones kept whole
  runs:
    strategies: [uniform, dedup, balanced]
    variants: [pluto, cafe]
    planners: [pluto, cafe]
    splits: [random, hard, stationary]  # one driver step each, in this order (~4-5 min a planner
                                        # for each Test14 set, ~3 for the stationary set)
    observations: [nonreactive]
