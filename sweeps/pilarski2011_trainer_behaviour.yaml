# Issue 12, 2011: the simulated trainer's behaviour as a study. Which behaviours make the learned policy
# track the targets for the majority of the test session? The report's heat map is over the first two
# parameters below (a held key auto-repeating, and the reaction delay).
#
# Uses Pilarski2011Config.trainer (papers/pilarski2011/human_reward.py TrainerBehaviour: SimulatedTrainer's
# arguments, issue 12):
#   trainer.hold             a held key auto-repeating (repeat_rate 30 /s after repeat_delay 0.5 s)
#   trainer.reaction_median  s, the reaction delay's median
#   trainer.on_target_rate   approval of a held pose, as a fraction of the full rate (1.0: full rate)
#   trainer.inconsistency    the wrong-sign rate
# and turns off the report's own human-reward study (study.enabled: the sweep is the study). A version without
# these fields refuses the spec naming 'trainer.hold' (or 'study.enabled').
experiment: pilarski2011
name: 2011 human reward - the trainer's behaviour
base: paper
config:
  study.enabled: false
grid:
  trainer.hold: [false, true]
  trainer.reaction_median: [0.0, 0.25, 0.5]
  trainer.on_target_rate: [0.25, 1.0]
  trainer.inconsistency: [0.0, 0.05, 0.1]
  reward_trace_decay: [0.01, 0.9, 0.995]
  lambda_: [0.3, 0.7]
seeds: 2
report:
  metrics: ["human.test_*", "human.final_reward_mean", "human.sigma_end*"]
