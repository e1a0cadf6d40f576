# SAC from the scripted push's demonstrations (training/demo_buffer.py), RLPD-style: the
# replay buffer holds the online data and, beside it, a fixed buffer of scripted-push
# episodes (dmg-gym collect-push-demos); every batch takes demo_fraction of its rows from
# the demonstrations. The actor is first cloned from them (bc_steps), then the critics are
# trained on them with the actor frozen (critic_warmup), then RL runs with a cloning term
# in the actor loss (bc_weight) that keeps the actor near the demonstrations.
# YumiInHand-v0's side layout, translations and rotations ("mixed"), trained under the
# domain randomization; checkpoints picked on held-out goals (eval_seed .. +eval_episodes).
#   dmg-gym collect-push-demos --dataset-id dmg-gym/yumipush-side-scripted-v0 --episodes 300
#   dmg-gym train --algo sac --config training/configs/sac_demos.yml --timesteps 300000 ...
# Run keys: RUN_KEYS of training/config.py; every other key goes to stable_baselines3.SAC
# (no HER: the demonstrations' goals are the scripted push's, see docs/rl_push.md).
dmg_gym/YumiPush-v0:
  n_envs: 1
  vec_env: dummy
  checkpoint_freq: 20000
  drop_penalty: true
  demos: dmg-gym/yumipush-side-scripted-v0
  demo_fraction: 0.5
  bc_steps: 10000
  bc_log_std: -2.0
  bc_weight: 5.0  # cloning term in the actor loss during RL (TD3+BC-style, x mean |Q|)
  critic_warmup: 5000
  actor_freeze: 5000  # the critics first learn the cloned actor's own transitions
  eval_freq: 10000
  eval_seed: 5000
  eval_episodes: 20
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
  buffer_size: 200000
  learning_starts: 0  # the cloned actor acts from the first step (SB3 acts at random before)
  batch_size: 256
  learning_rate: 0.0001
  gamma: 0.95
  tau: 0.01
  ent_coef: auto_0.01  # "auto" starts at 1: the entropy term then swamps the cloned actor
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [256, 256]
    n_critics: 2
    features_extractor_class: ScaledDictExtractor
    features_extractor_kwargs:
      preset: yumi_push
