# The paper's ablation (Table I): 3 systems x 5 subjects x 10 seeds = 150 trials.
#   python -m hit_sim.sweep scenarios/ablation.yaml --out runs/ablation
name: ablation
base: hit.yaml
grid:
  system: [coexistence, cooperation, hit]
  human.subject: [s1, s2, s3, s4, s5]
seeds: {start: 0, count: 10}
