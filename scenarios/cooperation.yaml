# Cooperation Mode Baseline (paper §V): admittance control only; the robot is
# passively compliant and the human guides it to every push.
base: hit.yaml
name: cooperation
system: cooperation
