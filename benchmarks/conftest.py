"""Fixtures shared by the benchmarks (the same as the sampler tests use)."""

from tests.samplers.conftest import hrp2, reachable_area  # noqa: F401  (fixtures)
