"""The runner layer: one tick, a walk run to its end, results, experiments, probe datasets."""
