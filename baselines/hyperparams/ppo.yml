# PPO hyperparameters (stable-baselines3) of the reference rows beside TRPO (drl-continuous-ppo,
# mdrl-continuous-ppo; baselines/ppo.py), keyed like trpo.yml: `default` <- `continuous` (every
# continuous-action task) <- a suite task's entry (cut_<id>_<name>).
#
# The budget is TRPO's (20 iterations of a 500-step batch of whole episodes, 10 000 steps per
# candidate, on the same 200 training levels), the network the same 32 x 32 tanh MLP and the
# discount 1, so that a difference between a TRPO row and its PPO row is the algorithm's. The rest
# are sb3's usual PPO settings: a fitted value function with GAE (lambda 0.95), 10 epochs of
# minibatches of 64 per iteration, clip 0.2, Adam 3e-4.
default:
  net_arch: [32, 32]
  activation: tanh
  n_steps: 500
  n_envs: episodes
  iterations: 20
  gamma: 1.0
  gae_lambda: 0.95
  levels: 200
  learning_rate: 0.0003
  n_epochs: 10
  batch_size: 64
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true

continuous:
  log_std_init: -0.7          # std 0.5 unit per step at the start (sb3's default 0 saturates the unit box)
