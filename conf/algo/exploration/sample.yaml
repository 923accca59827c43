# Soft actor-critic exploration: the stochastic policy's own samples (no added noise),
# after uniform random warm-up frames (itdt_rl.modules.SamplingPolicy).
_target_: itdt_rl.modules.SamplingPolicy
warmup_frames: 20000
