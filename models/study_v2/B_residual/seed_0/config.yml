policy: MlpPolicy
timesteps: 300000
n_envs: 16
max_episode_steps: 40
torch_threads: 1
eval_freq: 100000
checkpoint_freq: 100000
eval_seed: 12345
env_kwargs: {}
learning_rate: lin_1e-3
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
  net_arch:
  - 64
  - 64
  activation_fn: tanh
  log_std_init: -0.5
  features_extractor_class: identified
  features_extractor_kwargs:
    frequencies:
    - 0.5
    - 1
    - 2
    - 4
    - 8
compare_episode_steps: 40
eval_conditions:
- mu: 0.002
  alpha: 1.0
  Omega: 3.0
- mu: 0.002
  alpha: 1.0
  Omega: 40.0
- mu: 0.02
  alpha: 1.0
  Omega: 3.0
- mu: 0.02
  alpha: 1.0
  Omega: 40.0
- mu: 0.05
  alpha: 1.0
  Omega: 8.0
- mu: 0.05
  alpha: 1.0
  Omega: 80.0
env_id: ChatteringMeasuredResidual-v0
preset: study_myopic
seed: 0
