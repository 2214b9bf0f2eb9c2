# TRPO hyperparameters of the single-pinch-point DRL baseline (baselines/drl.py), keyed by suite task
# (cut_<id>_<name>, see benchmark.suite.ALL_TASKS). A task's entry overrides keys of `default`.
#
# `default` is the 2017 rllab run in sb3-contrib terms: categorical MLP policy 32 x 32 (tanh),
# a batch of 500 environment steps per iteration, 20 iterations (10 000 steps per candidate
# pinch point), step size 0.01 (the KL trust region, target_kl) and discount 1. rllab estimated
# advantages with lambda = 1 and a zero baseline (the advantages are the Monte Carlo returns); so do we.
default:
  net_arch: [32, 32]          # hidden layers of the policy and of the value function
  activation: tanh            # tanh | relu
  n_steps: 500                # environment steps per iteration (the batch), summed over all environments
  n_envs: episodes            # `episodes`: the batch is round(n_steps / episode length) whole episodes, one per
                              # environment (several each past 16 environments), so no episode is cut at the
                              # batch's end; an integer k: k environments of exactly n_steps / k steps each
  iterations: 20              # policy updates; total_timesteps = iterations * batch
  target_kl: 0.01             # TRPO step size (max KL between successive policies)
  gamma: 1.0                  # discount
  gae_lambda: 1.0             # advantage estimation (1 = Monte Carlo, as rllab)
  baseline: zero              # zero: the value function predicts exactly 0 and is never fitted (rllab's
                              # ZeroBaseline); critic: a fitted value function (the three keys below)
  learning_rate: 0.001        # value-function optimiser (Adam); baseline: critic only
  n_critic_updates: 10        # value-function epochs per iteration; baseline: critic only (zero: none)
  batch_size: 100             # value-function minibatch (the divisor of the batch closest to this); critic only
  cg_max_steps: 15            # conjugate-gradient iterations of the natural gradient
  cg_damping: 0.1
  line_search_max_iter: 10
  line_search_shrinking_factor: 0.8
  normalize_advantage: true
  levels: 200                 # training levels: every training episode's seed (its run-to-run variation) is one of
                              # 200 fixed seeds, never a selection or test seed (benchmark/core/seeds.py); their
                              # settled sheets are computed once per process

# Per-task entries override keys of `default`, e.g.
# cut_17_meander:
#   iterations: 30

# The continuous-action variants (drl-continuous, mdrl-continuous): a diagonal Gaussian policy over the
# move; its initial std is 0.5 unit per step (sb3's default log std 0, std 1, saturates the unit box).
# Every other setting is the 2017 run's above: the same budget, network, step size and zero baseline.
continuous:
  log_std_init: -0.7
