# PPO hyperparameters for `chatter-gym train` (read with yaml.safe_load: data only).
# Merge order: default < default.presets[p] < <env id> < <env id>.presets[p] < --hyperparams/--env-kwargs.
# Keys listed in agents.config.PPO_KEYS go to the PPO constructor; policy_kwargs is plain data
# (activation_fn by name: tanh, relu, elu, leaky_relu, gelu, silu).

default:
  policy: MlpPolicy
  timesteps: 100000
  n_envs: 16
  max_episode_steps: 20
  torch_threads: 1          # one thread: reproducible, and leaves the second core to the simulation
  eval_freq: 20000          # environment steps between evaluations on the pinned conditions
  checkpoint_freq: 50000    # environment steps between checkpoints (0: none)
  eval_seed: 12345
  env_kwargs: {}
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
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.0
  presets:
    tiny:                   # smoke tests: seconds, not a result
      timesteps: 512
      n_envs: 4
      n_steps: 32
      batch_size: 64
      n_epochs: 2
      eval_freq: 256
      checkpoint_freq: 256
      policy_kwargs: {net_arch: [8]}
    quick:
      timesteps: 60000
    full:
      timesteps: 600000
      eval_freq: 50000
      checkpoint_freq: 200000

Chattering-v0:
  env_kwargs:
    # The agent picks the family each step (STA or FOSMC), as the mu* rule and the oracle do:
    # at large Omega*mu FOSMC beats every STA design by a wide margin under this reward.
    controller: hybrid
    # Robustness constraint: k2 >= 1.1 Delta and M >= 1.1 delta, the margin every baseline uses
    # (Levant, HB-optimal, classical FOSMC). Without it the reward can favour k2 < Delta when
    # Omega*mu ~ 1, a design that gives up exact compensation of the disturbance; the schedule
    # would then win by giving up robustness. The oracle searches the same box (docs/agents.md).
    c2_range: [1.1, 8.0]
    m_range: [1.1, 8.0]
  # Held-out conditions of the periodic evaluation (EvalCallback); alpha = 1, off the compare grid.
  eval_conditions: &held_out_eval
    - {mu: 0.002, alpha: 1.0, Omega: 3.0}
    - {mu: 0.002, alpha: 1.0, Omega: 40.0}
    - {mu: 0.02, alpha: 1.0, Omega: 3.0}
    - {mu: 0.02, alpha: 1.0, Omega: 40.0}
    - {mu: 0.05, alpha: 1.0, Omega: 8.0}
    - {mu: 0.05, alpha: 1.0, Omega: 80.0}

# The same setting as a registered id: ChatteringHybrid-v0 has the hybrid family and the robust box
# built in (chatter_gym.envs.registration), so it needs no env_kwargs here.
ChatteringHybrid-v0:
  eval_conditions: *held_out_eval
