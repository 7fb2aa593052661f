"""Benchmarks of issue 12 (``make bench`` runs ``python -m benchmarks``; see ``__main__``)."""
