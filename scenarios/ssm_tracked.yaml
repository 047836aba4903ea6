# Speed and separation monitoring with the person's speed as tracked (ISO/TS 15066 §5.5.4.2.3 lets a
# monitored speed replace ISO 13855's 1.6 m/s): coexistence + SSM and HIT + SSM, 5 subjects x 10 seeds
# = 100 trials, the same (seed, subject) pairs as ablation_ssm.yaml (issue 18's answer, README).
#   python -m hit_sim.sweep scenarios/ssm_tracked.yaml --out runs/ssm_tracked --workers 2
name: ssm_tracked
base: hit.yaml
grid:
  system: [coexistence_ssm, hit_ssm]
  ssm.human_speed: [tracked]
  human.subject: [s1, s2, s3, s4, s5]
seeds: {start: 0, count: 10}
