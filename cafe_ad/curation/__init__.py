"""Curation: training splits chosen by strategy (uniform, type cap, balanced, de-duplicated, hard)."""
