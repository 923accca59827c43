"""Tests of the algorithm parts: modules, losses, updaters, replay, configs, training.

A package, so that its test module names never clash with another test folder's.
"""
