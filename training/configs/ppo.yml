# PPO hyperparameters per env id (RL Zoo style; dense reward, no HER). Run keys: n_envs,
# vec_env, checkpoint_freq, env_kwargs, eval_randomization; every other key goes to
# stable_baselines3.PPO.
dmg_gym/YumiPush-v0:
  n_envs: 2
  vec_env: dummy
  checkpoint_freq: 20000
  drop_penalty: true  # a drop costs the rest of the episode (training/wrappers.py)
  env_kwargs:
    task: translation
    reward_type: dense
  eval_randomization:
    friction_scale_range: [0.7, 1.3]
    mass_range_kg: [0.05, 0.2]
    camera_pos_noise_m: 0.002
    camera_rot_noise_rad: 0.02
  policy: MultiInputPolicy
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [256, 256]
    features_extractor_class: ScaledDictExtractor
    features_extractor_kwargs:
      preset: yumi_push
