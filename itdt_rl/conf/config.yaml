# The run config of `python -m itdt_rl.train`: one group per part of the library. The
# defaults are registered from the code (itdt_rl.registry); docs/configuration.md
# lists every key.
defaults:
  - env: itdt            # itdt_rl/envs        (ITDTConfig)
  - algo: su_hatd3       # itdt_rl/assembly    (objective + updater + exploration)
  - model: default       # itdt_rl/modules     (ModelConfig: actor and critic networks)
  - replay: default      # itdt_rl/replay      (ReplayConfig)
  - train: default       # itdt_rl/training    (TrainConfig)
  - override hydra/help: itdt_train  # --help: conf/hydra/help/itdt_train.yaml
  - _self_

seed: 0
# resume=<run dir>: continue that run from its last checkpoint, in that directory.
resume: null

hydra:
  run:
    dir: ${itdt_or:${resume},outputs/${algo.name}/${now:%Y-%m-%d}/${now:%H-%M-%S}}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${algo.name}_seed${seed}
  job:
    chdir: false
  callbacks:
    report_failed_jobs:  # each failed job of a sweep names its overrides (and failed_jobs.txt)
      _target_: itdt_rl.utils.hydra_callbacks.ReportFailedJobs
