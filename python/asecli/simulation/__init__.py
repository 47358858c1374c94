"""Time simulation front end of the engine's hybrid simulator (``ase::sim``): runs,
signal metrics, LCO sweeps and the scipy reference."""
