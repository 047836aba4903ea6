# The HIT system (paper §IV): hierarchical intention tracking switching between the
# coexistence module (task queues, APF, force-controlled push) and the cooperation
# module (APF to the wrist, admittance, release). Every other key keeps its default;
# see reference.yaml for all of them.
name: hit
system: hit
human:
  subject: s1
