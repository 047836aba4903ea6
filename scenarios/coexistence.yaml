# Coexistence Mode Baseline (paper §V): low-level intention tracking only; the robot
# works concurrently with the human at 30 % speed but cannot be guided, so it does
# not recover failed pushes.
base: hit.yaml
name: coexistence
system: coexistence
