# 100 held-out recordings for the trackers' benchmark: the first 50 test-split people of population 0
# ([n for n in population_names(0, 300) if person_split(n) == "test"][:50]), habit orders, seeds 0 and 1.
# python -m hit_sim.record examples/trackers/test100.yaml --out test100.h5 --workers 2
name: test100
base:
  base: hit
  time_limit: 120
  human: {order_model: habit}
grid:
  human.subject: [pop0-008, pop0-009, pop0-020, pop0-022, pop0-023, pop0-024, pop0-027, pop0-033, pop0-034, pop0-035, pop0-036, pop0-056, pop0-058, pop0-060, pop0-061, pop0-067, pop0-069, pop0-075, pop0-077, pop0-082, pop0-089, pop0-092, pop0-103, pop0-125, pop0-131, pop0-132, pop0-139, pop0-141, pop0-146, pop0-147, pop0-150, pop0-151, pop0-161, pop0-163, pop0-167, pop0-168, pop0-171, pop0-177, pop0-181, pop0-186, pop0-188, pop0-190, pop0-191, pop0-197, pop0-202, pop0-203, pop0-211, pop0-229, pop0-232, pop0-234]
seeds: [0, 1]
