# Google Benchmark programs. Speed targets live here, never in unit tests.
