# Issue 12, 2011: the human reward's trace decay (r <- reward_trace_decay r + r_h, per 5 ms step) and the
# actor-critic's lambda, on the paper's protocol (750k goal-reward steps, 300k human-reward steps), with
# the default simulated trainer. The report's own human-reward study is off (study.enabled, issue 12's field).
experiment: pilarski2011
name: 2011 human reward - trace decay x lambda
base: paper
config:
  study.enabled: false
grid:
  reward_trace_decay: [0.01, 0.5, 0.9, 0.97, 0.99, 0.995]
  lambda_: [0.0, 0.3, 0.7, 0.9]
seeds: 3
report:
  metrics: ["human.test_*", "human.final_reward_mean", "human.sigma_end*"]
