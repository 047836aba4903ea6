# Speed and separation monitoring with ISO 13855's 1.6 m/s for the person's approach speed (the
# conservative option, for a cell that does not monitor the person's speed): coexistence + SSM and
# HIT + SSM, 5 subjects x 10 seeds = 100 trials, the same (seed, subject) pairs as ablation_ssm.yaml.
# Most run to the 240 s limit (README, "Speed and separation monitoring").
#   python -m hit_sim.sweep scenarios/ssm_iso13855.yaml --out runs/ssm_iso13855 --workers 2
name: ssm_iso13855
base: hit.yaml
grid:
  system: [coexistence_ssm, hit_ssm]
  ssm.human_speed: [iso13855]
  human.subject: [s1, s2, s3, s4, s5]
seeds: {start: 0, count: 10}
