# Residual SAC on the scripted push (training/residual.py): the applied action is the
# scripted push's (dmg_gym/envs/push/scripted.py) plus residual_scale x the policy's.
# Trained under the domain randomization, in YumiInHand-v0's side layout, translations and
# rotations ("mixed"), so the same model runs the pushes of the DMG expert.
#   dmg-gym train --algo sac --config training/configs/sac_residual.yml ...
# Run keys: n_envs, vec_env, checkpoint_freq, env_kwargs, eval_randomization, drop_penalty,
# residual_scale; every other key goes to stable_baselines3.SAC (no HER: relabelling a goal
# changes the scripted action the stored residual was added to).
dmg_gym/YumiPush-v0:
  n_envs: 2
  vec_env: dummy
  checkpoint_freq: 20000
  drop_penalty: true
  residual_scale: 0.25
  actor_burn_in: 20000  # critic learns the scripted push's values first
  env_kwargs:
    task: mixed
    layout: side
    reward_type: sparse
    friction_scale_range: [0.7, 1.3]
    mass_range_kg: [0.05, 0.2]
    camera_pos_noise_m: 0.002
    camera_rot_noise_rad: 0.02
  eval_randomization:
    friction_scale_range: [0.7, 1.3]
    mass_range_kg: [0.05, 0.2]
    camera_pos_noise_m: 0.002
    camera_rot_noise_rad: 0.02
  policy: MultiInputPolicy
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.95
  tau: 0.02
  ent_coef: auto_0.05
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [256, 256]
    n_critics: 2
    log_std_init: -2.0
    features_extractor_class: ScaledDictExtractor
    features_extractor_kwargs:
      preset: yumi_push
