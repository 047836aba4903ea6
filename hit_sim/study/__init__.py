"""What a trial records and how a study runs and reads it: the trace (:mod:`~hit_sim.study.trace`), the
metrics (:mod:`~hit_sim.study.metrics`), sweeps (:mod:`~hit_sim.study.sweep`, run by the executors of
:mod:`~hit_sim.study.executors`), the results tables (:mod:`~hit_sim.study.results`), the paper's
findings (:mod:`~hit_sim.study.findings`), the figures (:mod:`~hit_sim.study.figures`) and the speed
benchmark (:mod:`~hit_sim.study.bench`). Their commands are ``python -m hit_sim.sweep``,
``hit_sim.findings`` and ``hit_sim.bench``."""
