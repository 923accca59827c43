# @package _global_
# The reference policies of Fig. 5 (N=5, R=40): the same sweep as fig4a_references, under
# its own output folder (runs of fig4a_references serve as well).
#   python -m itdt_rl.evaluate -m +experiment=fig5_references
defaults:
  - fig4a_references
  - _self_

hydra:
  sweep:
    dir: multirun/fig5_references/${now:%Y-%m-%d}/${now:%H-%M-%S}
