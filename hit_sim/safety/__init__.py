"""Safety: speed and separation monitoring (:mod:`~hit_sim.safety.ssm`), the contact and separation
monitors (:mod:`~hit_sim.safety.monitors`) and their compiled helpers (:mod:`~hit_sim.safety._kernels`)."""
