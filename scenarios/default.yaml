# The quickstart trial: the HIT system with subject s1, written with its video.
#   python -m hit_sim.run scenarios/default.yaml --out runs/default
base: hit.yaml
name: default
output:
  video: true
