"""Helpers the tests share: the probe side of the contract, runs of the graph, closed-loop harnesses,
message samples and comparisons (imported by the test modules, never collected as tests)."""
