"""Campaigns: sweeps of scenario fields over a dask cluster, stored, searched and reported."""
