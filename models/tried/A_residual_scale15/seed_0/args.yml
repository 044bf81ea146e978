env_id: ChatteringResidual-v0
timesteps: null
seed: 0
n_envs: null
preset: study
env_kwargs:
  residual_scale: 1.5
hyperparams: {}
out_dir: models/tried/A_residual_scale15/seed_0
tensorboard: false
eval_freq: null
progress_bar: false
resume_from: null
overwrite: false
