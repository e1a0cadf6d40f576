# SAC + HER hyperparameters per env id (RL Zoo style; the Fetch push entry, sized for 2 CPU
# cores). Run keys: n_envs, vec_env, checkpoint_freq, env_kwargs, eval_randomization; every
# other key goes to stable_baselines3.SAC. replay_buffer_class / features_extractor_class
# are names resolved by training.train.algo_kwargs.
dmg_gym/YumiPush-v0:
  n_envs: 2
  vec_env: dummy
  checkpoint_freq: 20000
  drop_penalty: true  # a drop costs the rest of the episode (training/wrappers.py)
  env_kwargs:  # nominal physics (training under eval_randomization: 0 % success at 45k steps)
    task: translation
    reward_type: sparse
  eval_randomization:
    friction_scale_range: [0.7, 1.3]
    mass_range_kg: [0.05, 0.2]
    camera_pos_noise_m: 0.002
    camera_rot_noise_rad: 0.02
  policy: MultiInputPolicy
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs:
    n_sampled_goal: 4
    goal_selection_strategy: future
  buffer_size: 1000000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.001
  gamma: 0.95
  tau: 0.05
  ent_coef: auto
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [256, 256]
    n_critics: 2
    features_extractor_class: ScaledDictExtractor
    features_extractor_kwargs:
      preset: yumi_push
