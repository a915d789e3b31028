"""The test suite; :mod:`tests.oracles` holds the independent NumPy re-implementations."""
