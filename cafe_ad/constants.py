"""Units and rates that several packages share (ground floor: imports nothing).

nuPlan timestamps are integer microseconds; its lidar_pc rows (the frames every log table hangs
on) come at 20 Hz, the devkit's ``NuPlanScenario._database_row_interval`` of 0.05 s.
"""

US_PER_S = 1_000_000  # microseconds per second
LOG_ROW_HZ = 20  # nuPlan lidar_pc rows per second
LOG_ROW_INTERVAL_S = 1.0 / LOG_ROW_HZ  # 0.05 s, the same float as the devkit's literal
LOG_ROW_US = US_PER_S // LOG_ROW_HZ  # 50_000 µs between rows
