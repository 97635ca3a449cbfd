"""Benchmarks run by ``mhmap bench WHAT`` (each module has ``main(args)``)."""
