"""Benchmarks behind ``screwgrasp bench``: functions that measure and return numbers."""
