"""Batches of runs whose numbers the docs cite: compensation, ablation, estimators, postures,
calibration, real noise."""
