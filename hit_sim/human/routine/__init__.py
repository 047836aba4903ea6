"""The person's routine, one room per activity: fetching and aligning a part (:mod:`.fetch`), guiding
the robot (:mod:`.guide`), pressing a part home through it (:mod:`.press`) and supervising the parts
(:mod:`.supervise`). Each is a mixin of :class:`hit_sim.human.agent.HumanAgent`, which holds the
script's state, its motion primitives and the order of the activities (``_main``)."""
