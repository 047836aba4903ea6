# A small sweep for tests: 3 systems x 2 subjects x 1 seed, 3 s simulated each.
name: small
base:
  base: ../../scenarios/hit.yaml
  time_limit: 3.0
  output: {figures: false}
grid:
  system: [coexistence, cooperation, hit]
  human.subject: [s1, s2]
seeds: [0]
