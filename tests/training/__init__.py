"""Tests of checkpoints, resume and policy files.

A package, so that its test module names never clash with another test folder's.
"""
