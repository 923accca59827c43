"""itdt_rl: TorchRL components for multi-agent RL in UAV-assisted generative-AI digital twins.

The environment of Li et al.'s GAI-empowered intelligent-transportation digital twin,
SU-HATD3 and its baselines (HADDPG, MATD3, MADDPG) composed from reusable modules, and
non-learned references (greedy, the exact per-slot optimum, an upper bound).
"""
__version__ = "0.1.0"
