"""The walk: one episode's loop (:class:`~steadystep.sim.walk.session.WalkSession`), its settings, the
attitude log, snapshots, and the lookahead reference that plays the walk from them."""
