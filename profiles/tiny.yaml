# tiny: the end-to-end test profile (every stage in a few minutes).
