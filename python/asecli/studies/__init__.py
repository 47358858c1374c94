"""Open-loop studies of a model file written as reports (incompressible and per Mach)."""
