"""Tests of the ITDT environment: hand-worked slots, invariants, specs, seeding, configs.

A package, so that its test module names never clash with another test folder's.
"""
