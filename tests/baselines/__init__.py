"""Tests of the reference controllers and the per-slot optimum."""
