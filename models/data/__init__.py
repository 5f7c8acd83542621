"""Training data for the metric network: cuboids, task screws, SOCP labels, Parquet chunks on Dask."""
