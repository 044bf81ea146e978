# PPO hyperparameters in RL Zoo format (rl_zoo3.train --conf-file), for the registered ids.
#   python -m rl_zoo3.train --algo ppo --env ChatteringHybrid-v0 --gym-packages chatter_gym \
#       --conf-file agents/hyperparams/zoo_ppo.yml
# The values are those of agents/hyperparams/ppo.yml (default block; tests/agents/test_agents_zoo.py
# checks that they agree). No env_kwargs: each id carries its arguments, so the Zoo's evaluation
# env, enjoy and record_video build the same env as training. policy_kwargs is plain data (the
# activation is PPO's default, tanh), never code for the Zoo to eval.
ChatteringHybrid-v0: &chattering_ppo
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 16
  learning_rate: 0.001
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gamma: 0.5
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}

Chattering-v0: *chattering_ppo
