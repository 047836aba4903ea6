# HIT with speed and separation monitoring (hit_sim.safety.ssm, docs/ssm.md): the
# coexistence module runs at the speed S_p allows instead of the fixed 30 %; guidance
# and the switching are HIT's. The person's approach speed in S_h is their tracked speed
# (ISO/TS 15066 §5.5.4.2.3 allows it where the speed is monitored); `human_speed: iso13855`
# takes ISO 13855's 1.6 m/s instead, the conservative option (scenarios/ssm_iso13855.yaml).
base: hit.yaml
name: hit_ssm
system: hit_ssm
ssm:
  human_speed: tracked
