"""Background traffic of the synthetic world: vehicles, cyclists, pedestrians and static objects."""
