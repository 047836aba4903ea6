"""The work cell's model: the MJCF scene (:mod:`~hit_sim.cell.scene`), the connectors' geometry
(:mod:`~hit_sim.cell.connectors`), the insertion rules (:mod:`~hit_sim.cell.insertion`) and the
hand's coupling to the gripper (:mod:`~hit_sim.cell.coupling`)."""
