"""What a trial records and how a study reads it: the trace (:mod:`~hit_sim.study.trace`), the metrics
(:mod:`~hit_sim.study.metrics`), the results tables (:mod:`~hit_sim.study.results`) and the figures
(:mod:`~hit_sim.study.figures`). The commands that run and read studies are ``hit_sim.sweep`` and
``hit_sim.findings``."""
