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
  # sim_threads (default 1): the kernel's threads while PPO steps the env. 2 on an idle machine of
  # two cores or more (--hyperparams sim_threads:2): the same model bit for bit, less wall time
  # (benchmarks/bench_env.py --sim-threads 2); 1 when trainings run side by side.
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
    # Training ranges: they cover the held-out grid of `chatter-gym compare` (mu in
    # [5e-4, 0.2], Omega in [0.5, 300]) with a margin, so the comparison tests interpolation, not
    # extrapolation; the reward depends on the condition through mu*Omega only, 1.6e-4 to 100 here.
    mu_range: [4.0e-4, 0.25]
    Omega_range: [0.4, 400.0]
  # Training episodes of 10 decisions: the condition is constant within an episode and gamma = 0.5,
  # so shorter episodes mean more conditions per update; the comparison always runs 20 decisions.
  max_episode_steps: 10
  compare_episode_steps: 20
  # The reward depends on the condition only through mu*Delta/delta: the networks see that one
  # number (agents/features.py), not three squashed logs (tried first; studies/learned_schedules/README.md).
  policy_kwargs:
    features_extractor_class: mu_omega
  presets:
    study:                  # the multi-seed study (one seed per run, <= 20 min each)
      timesteps: 500000
      eval_freq: 100000
      checkpoint_freq: 100000
  # Held-out conditions of the periodic evaluation (EvalCallback); alpha = 1, off the compare grid.
  eval_conditions: &held_out_eval
    - {mu: 0.002, alpha: 1.0, Omega: 3.0}
    - {mu: 0.002, alpha: 1.0, Omega: 40.0}
    - {mu: 0.02, alpha: 1.0, Omega: 3.0}
    - {mu: 0.02, alpha: 1.0, Omega: 40.0}
    - {mu: 0.05, alpha: 1.0, Omega: 8.0}
    - {mu: 0.05, alpha: 1.0, Omega: 80.0}

# Setting A with residual actions: ChatteringResidual-v0 has the hybrid family, residual actions and the
# robust box built in, and each action is a bounded correction of hb_reward_rule's design
# (chatter_gym/envs/residual.py): the zero action is the rule, so PPO starts from it and only has
# to learn where and how to depart from it. Otherwise the recipe of Chattering-v0 above.
ChatteringResidual-v0:
  env_kwargs:
    mu_range: [4.0e-4, 0.25]
    Omega_range: [0.4, 400.0]
  max_episode_steps: 10
  compare_episode_steps: 20
  # linear decay to 0 (RL Zoo's notation): the deterministic schedule settles instead of wandering
  # where the reward barely depends on the correction (tried with a constant 1e-3 first)
  learning_rate: lin_1e-3
  policy_kwargs:
    features_extractor_class: mu_omega
    # sin/cos of log10(mu Omega) at 0.5-8 cycles per decade: the reward's ridges are 0.1-0.2 decades wide
    features_extractor_kwargs: {frequencies: [0.5, 1, 2, 4, 8]}
    # wider initial exploration (std 0.61): overriding the rule's family pays only together with a
    # large enough k1 correction (mu Omega = 0.16-0.2), a joint event that std 0.37 rarely sampled
    log_std_init: -0.5
  presets:
    # the study's first recipe (studies/learned_schedules/README.md)
    study:
      timesteps: 500000
      eval_freq: 100000
      checkpoint_freq: 100000
    # setting A's recipe of record (studies/learned_schedules/study.py): asymmetric actor-critic
    # (agents/asymmetric.py): the critic also sees the disturbance's phase (env argument critic_phase),
    # the actor does not. At small mu*Omega that phase sets most of the training reward's spread between
    # episodes (python -m studies.learned_schedules.reward_noise), noise a blind critic leaves in the
    # actor's advantages. Chosen over `study` on the validation set (studies/learned_schedules/README.md);
    # models/study/A (seeds 0-2)
    study_asymmetric:
      timesteps: 500000
      eval_freq: 100000
      checkpoint_freq: 100000
      env_kwargs: {critic_phase: true}
      policy: AsymmetricMlpPolicy
      policy_kwargs:
        features_extractor_class: privileged
        features_extractor_kwargs: {inner: mu_omega, privileged: 2}
    # the asymmetric critic with the residual's box edges clipped, not reflected (env argument
    # residual_edge): in the FOSMC band the rule's M = 1.1 delta sits on the robust edge and the
    # deterministic a_m wanders in the flat dead band (python -m studies.learned_schedules.action_probe); reflected, a step
    # past either edge of the band raises M, clipped only a positive one does
    study_asymmetric_clip:
      timesteps: 500000
      eval_freq: 100000
      checkpoint_freq: 100000
      env_kwargs: {critic_phase: true, residual_edge: clip}
      policy: AsymmetricMlpPolicy
      policy_kwargs:
        features_extractor_class: privileged
        features_extractor_kwargs: {inner: mu_omega, privileged: 2}
    # the study's first recipe with a second exact detent of the residual c1 action (env argument
    # residual_detent; docs/env.md): a_c1 in [0.4, 0.65] applies the mu* rule's c1 = 2.127 exactly, so
    # both reference rules are actions the policy can hold. Tried after the study and rejected on the
    # validation set (studies/learned_schedules/README.md); kept so that run can be reproduced.
    study_detent:
      timesteps: 500000
      eval_freq: 100000
      checkpoint_freq: 100000
      env_kwargs: {residual_detent: true}
  eval_conditions: *held_out_eval

# The same setting as a registered id: ChatteringHybrid-v0 has the hybrid family and the robust box
# built in (chatter_gym.envs.registration), so it needs no env_kwargs here.
ChatteringHybrid-v0:
  eval_conditions: *held_out_eval

# Setting B: unknown actuator (measured observation, drift on; registered kwargs in
# chatter_gym/envs/registration.py). Episodes of 40 decisions let the schedule identify mu and follow its drift.
ChatteringMeasured-v0:
  max_episode_steps: 40
  compare_episode_steps: 40
  gamma: 0.9                # the state (the last measurement) now matters over several steps
  gae_lambda: 0.95
  # A omega P in the loop's scale-free units (A Delta/delta^2, omega delta/Delta, P/delta^2) and
  # the previous action: the scaling that makes mu*Omega the only condition (agents/features.py)
  policy_kwargs:
    features_extractor_class: measured_scaled
  presets:
    study:                  # 300k steps: the shared machine's budget for three seeds of each setting
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
  eval_conditions: *held_out_eval

# Setting B with residual actions around hb_identify (ChatteringMeasuredResidual-v0): the measured
# observation, drift and episodes of ChatteringMeasured-v0, and each action a bounded correction of
# hb_identify's design (the HB design for this reward at the mu identified from the last measurement;
# chatter_gym/envs/residual.py), so PPO starts from the identifying design, as A starts from
# hb_reward_rule. The policy sees the base's identified mu_hat*Omega with A's Fourier features.
# Setting B's recipe of record is the preset study_myopic (gamma 0.5; agents/study.py uses it for
# B_residual), chosen on the validation set over study (gamma 0.9, the first residual study) and the
# gamma-0.9 variants below (studies/learned_schedules/README.md).
ChatteringMeasuredResidual-v0:
  max_episode_steps: 40
  compare_episode_steps: 40
  gamma: 0.9
  gae_lambda: 0.95
  learning_rate: lin_1e-3
  policy_kwargs:
    features_extractor_class: identified
    features_extractor_kwargs: {frequencies: [0.5, 1, 2, 4, 8]}
    log_std_init: -0.5
  presets:
    study:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
    # generalized state-dependent exploration (Raffin et al. 2021, SB3's use_sde): the exploration
    # noise is a function of the state, drawn once per rollout, so an override of the base's family
    # is held across the steps of a region of mu_hat*Omega instead of tried for one step at a time
    # (a one-step switch pays the integrator's restart and looks worse than it is held). std of the
    # noise weights exp(-2) times the 64 latent units' norm (RL Zoo's log_std_init for gSDE).
    study_gsde:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
      use_sde: true
      sde_sample_freq: -1
      policy_kwargs:
        log_std_init: -2.0
    # wider exploration (std 1): overriding the base's FOSMC with STA near the switch pays only with
    # c1 raised by ~40 % at the same time (a joint event, as in setting A at mu*Omega = 0.16-0.2)
    study_explore:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
      policy_kwargs:
        log_std_init: 0.0
    # an entropy bonus: the learned std of the family action otherwise shrinks to ~0.2 within 300k
    # steps (the base is right almost everywhere), after which an override beyond |a0| = 1/2 is no
    # longer sampled where it would pay
    study_entropy:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
      ent_coef: 0.01
    # the family nearly free (|s| = 0.1 instead of 1/2; the gains stay residual with their dead bands):
    # the base's family is kept for |a0| < 0.1, so a fresh policy samples the other family ~44 % of the
    # time everywhere, as the absolute recipe (ChatteringMeasured-v0), which learns the family near the
    # switch, does; the zero action is still hb_identify
    study_freefamily:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
      env_kwargs:
        residual_select_offset: 0.1
    # the recipe of record: nearly myopic returns (A's gamma): an override of the base is credited
    # with its own interval's reward, not with the following ones, where a policy still following
    # the base reverts it
    study_myopic:
      timesteps: 300000
      eval_freq: 100000
      checkpoint_freq: 100000
      gamma: 0.5
      gae_lambda: 0.9
  eval_conditions: *held_out_eval
