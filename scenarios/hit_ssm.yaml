# HIT with speed and separation monitoring (issue 18, hit_sim.ssm, docs/ssm.md): the
# coexistence module runs at the speed S_p allows instead of the fixed 30 %; guidance
# and the switching are HIT's.
base: hit.yaml
name: hit_ssm
system: hit_ssm
ssm:
  human_speed: iso13855
