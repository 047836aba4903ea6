# The study's headline numbers against the choices the paper does not fix, one at a time:
#   - the coexistence speed: the paper's "30 %" slider scales a program speed it does not give
#     (control.nominal_tcp_speed, 0.25 m/s by default: URScript's movel default);
#   - the push-goal noise: "a small uniform random noise" (control.push_goal_noise, ±4 mm);
#   - the subjects' alignment error: how precisely the people placed the parts
#     (human.align_error_scale times each profile's align_error_std).
# 7 settings x 3 systems x 5 subjects x 2 seeds = 210 trials, a few minutes on 2 cores:
#   python -m hit_sim.sweep scenarios/sensitivity.yaml --out runs/sensitivity --workers 2
#   python -m hit_sim.findings runs/sensitivity
name: sensitivity
base: hit.yaml
grid:
  system: [coexistence, cooperation, hit]
  human.subject: [s1, s2, s3, s4, s5]
list:
  - {}
  - {control.nominal_tcp_speed: 0.15}
  - {control.nominal_tcp_speed: 0.40}
  - {control.push_goal_noise: 0.002}
  - {control.push_goal_noise: 0.006}
  - {human.align_error_scale: 0.5}
  - {human.align_error_scale: 2.0}
seeds: {start: 0, count: 2}
