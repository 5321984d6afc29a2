"""`slung sweep`: Monte Carlo and grid sweeps over any mission key, on every core or a Dask
cluster. spec (the sweep file), sampling (runs and seeds by run index), runner (one run in a
worker), local (process pool), dask (Dask),
table (results CSV / Parquet, the .partial sidecar), session (a sweep from start to end, resume,
Ctrl-C), summary (pass rate, percentiles, worst runs, correlations), figures (--plots).
"""
