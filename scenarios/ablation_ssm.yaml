# Does speed and separation monitoring let coexistence and HIT match cooperation (paper §V's
# claim)? 5 systems x 5 subjects x 10 seeds = 250 trials: the 150 of ablation.yaml and
# the two monitored systems at the same (seed, subject) pairs, with the person's tracked speed in
# S_h (the default; scenarios/ssm_iso13855.yaml runs them with ISO 13855's 1.6 m/s).
#   python -m hit_sim.sweep scenarios/ablation_ssm.yaml --out runs/ablation_ssm --workers 2
name: ablation_ssm
base: hit.yaml
grid:
  system: [coexistence, cooperation, hit, coexistence_ssm, hit_ssm]
  human.subject: [s1, s2, s3, s4, s5]
seeds: {start: 0, count: 10}
