"""Safety-validation campaigns: sweeps and Monte Carlo over scenario keys (grid, random, LHS, Sobol),
failure probabilities with exact intervals, and falsification (CMA-ES or random search), run on Dask.

spec (campaign files) -> plan (checked samples) -> executor + worker (Dask, a fork per sample)
-> store (runs/<sample>/, records, summary.csv) -> report (report.md, plots); falsify drives the same
executor from an optimiser.
"""
