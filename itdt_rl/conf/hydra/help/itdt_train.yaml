# `python -m itdt_rl.train --help`: what the app does, its config groups, the keys most
# often changed (Hydra's help template; `--hydra-help` shows Hydra's own flags).
app_name: itdt-train
header: |
  ${hydra.help.app_name} (python -m itdt_rl.train): trains a multi-agent learner (SU-HATD3
  by default, or a baseline) on the ITDT environment, evaluates it on validation episodes
  and saves the best policy, the CSV curves and a checkpoint in hydra.run.dir.
footer: |
  Every key and its default: docs/configuration.md, or --cfg job for the resolved config.
  Hydra's own flags (sweeps with -m, launchers): --hydra-help.
template: |
  ${hydra.help.header}
  == Config groups (group=option) ==

  $APP_CONFIG_GROUPS

  == The keys most often changed ==

    algo=matd3                 the algorithm: su_hatd3, haddpg, matd3, maddpg, hasac, masac
                               (on-policy: mappo, ippo, happo)
    seed=1                     the run's seed
    env.num_uavs=10            the scale (and env.num_sensors=80)
    train.max_minutes=27       the wall-clock budget (or train.total_frames=800000
                               train.max_minutes=null: a budget in frames)
    train.init_from=<run dir>  start from a trained policy (another scale: its actors)

  Also: +preset=paper_literal (the paper's flat networks), train.device=cuda,
  resume=<run dir> (continue a run), -m seed=0,1,2 (a sweep).

  ${hydra.help.footer}
