"""Co-simulation: the planned system, the stepper (C kernel and its Python reference), the one
stepping loop of the master and its hooks (real-time pacing, limits)."""
