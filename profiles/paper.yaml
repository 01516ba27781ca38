# paper: real nuPlan at the paper scale. Set data.nuplan_root (or NUPLAN_DATA_ROOT) first.
