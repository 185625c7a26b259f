"""Benchmarks of bottomfollow (run ``python -m benchmarks``)."""
