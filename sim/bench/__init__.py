"""Benchmarks that need the body (``mhmap bench WHAT`` → ``sim.bench.WHAT:main(args)``).

Each prints figures measured in the same run (ratios between variants), never asserts timings.
"""
