"""Control laws: the ankle stabilizer, the CoP foot damping, the per-step feedback law and the grid of
CoM shifts the per-step laws choose from. Small objects with their gains; they read physics, never the
walk loop or the task."""
