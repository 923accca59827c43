# @package _global_
# Fig. 5: mean fidelity and mean delay per algorithm at N=5, R=40. These are the final
# evaluations of the Fig. 4a runs, so this is the fig4a sweep under its own output folder;
# runs of +experiment=fig4a serve as well (python -m itdt_rl.plot <fig4a dir> --figure fig5).
#   python -m itdt_rl.train -m +experiment=fig5
#   python -m itdt_rl.plot multirun/fig5/<date>/<time> --figure fig5
defaults:
  - fig4a
  - _self_

hydra:
  sweep:
    dir: multirun/fig5/${now:%Y-%m-%d}/${now:%H-%M-%S}
