"""Studies written as reports: open-loop studies of a model file (incompressible and per
Mach), and the aerodynamic-model errors of a case's controller (:mod:`.aero_error`)."""
