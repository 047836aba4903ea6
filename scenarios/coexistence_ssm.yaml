# The coexistence baseline with speed and separation monitoring (hit_sim.safety.ssm,
# docs/ssm.md): the robot's automated motion runs at the largest speed that keeps the
# separation at or above ISO/TS 15066's protective separation distance S_p, up to the
# UR5e's 1 m/s, instead of the fixed 30 % speed; a protective stop where even a crawl
# would not keep it. The person's approach speed in S_h is their tracked speed
# (`human_speed: iso13855` takes ISO 13855's 1.6 m/s, the conservative option); the ssm
# section's other keys keep their defaults (reference.yaml).
base: hit.yaml
name: coexistence_ssm
system: coexistence_ssm
ssm:
  human_speed: tracked
