"""cafe-ad: long-tail analysis, curation and CAFE-AD planner training on nuPlan-format data."""

__version__ = "0.1.0"
