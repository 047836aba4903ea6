# The learned trackers' training population (docs/results.md, "Learned trackers on held-out people"):
# the generated people pop0-000 ... pop0-059 (hit_sim.human.population), habit orders, 120 s HIT trials,
# seeds 0 and 1. python -m hit_sim.record examples/trackers/pop.yaml --out rec.h5 --workers 2
name: pop
base:
  base: hit
  time_limit: 120
  human: {order_model: habit}
grid:
  human.subject: [pop0-000, pop0-001, pop0-002, pop0-003, pop0-004, pop0-005, pop0-006, pop0-007, pop0-008, pop0-009, pop0-010, pop0-011, pop0-012, pop0-013, pop0-014, pop0-015, pop0-016, pop0-017, pop0-018, pop0-019, pop0-020, pop0-021, pop0-022, pop0-023, pop0-024, pop0-025, pop0-026, pop0-027, pop0-028, pop0-029, pop0-030, pop0-031, pop0-032, pop0-033, pop0-034, pop0-035, pop0-036, pop0-037, pop0-038, pop0-039, pop0-040, pop0-041, pop0-042, pop0-043, pop0-044, pop0-045, pop0-046, pop0-047, pop0-048, pop0-049, pop0-050, pop0-051, pop0-052, pop0-053, pop0-054, pop0-055, pop0-056, pop0-057, pop0-058, pop0-059]
seeds: [0, 1]
