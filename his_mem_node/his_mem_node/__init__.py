"""Motion-mode energy detector node (thesis Ch 3): VehicleState in, ModeEnergy out."""
