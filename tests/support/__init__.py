"""Builders shared by the tests and the benchmarks (importable, unlike the conftest modules).

nuplan_log: the one synthetic nuPlan log writer, which the test worlds describe their logs to
(tests/nuplan/conftest.py random logs, tests/sim/world.py, and the two below);
scenario_logs: logs of an ego driving +x with placed objects and tags, and params files;
feature_world: the feature tests' map and logs, and random feature samples;
training: tiny model / train configs, fake train batches and feature stores.
"""
