"""Defaults shared by the library, the case runner and the CLI: one place each.

SI units (Pa, m, s, Hz) except where the name says degrees.
"""
from __future__ import annotations

# Freeplay half-widths of the LCO studies and sweeps [deg].
FREEPLAYS_DEG = (0.05, 0.1, 0.2, 0.4)
# Dynamic pressures of the closed-loop step runs of an incompressible case [Pa].
STEP_Q = (0.0, 4000.0)
# Sample rate of the digital controller and of recorded simulation outputs [Hz].
SAMPLE_RATE_HZ = 2500.0
# Tolerance of a flutter search on the varied quantity (q or speed).
FLUTTER_TOLERANCE = 0.01
# Searched altitudes of a match point [m]; below 0 is the ISA continuation.
MATCHPOINT_ALTITUDE_RANGE = (-35000.0, 40000.0)
# Searched absolute q of the q-method study's instability limits [Pa].
QSTUDY_Q_RANGE = (-20000.0, 30000.0)
# Frequencies of each mu sweep of the robust flutter search.
MU_GRID_POINTS = 120
# Wall-time limit of one synthesis worker [s]: a single design, and in the case runner.
SYNTHESIS_TIMEOUT_S = 300.0
# Wall-time limit of one other SLICOT call (AB09AD reduction, AB13DD H∞ norm, AB13MD μ
# bound, SB10YD D-scale fit) [s], in its worker process (asecli.lti.bounded): each takes
# milliseconds to a second on this tool's systems, so one that runs this long is stuck.
SLICOT_TIMEOUT_S = 120.0
RUNNER_TIMEOUT_S = 600.0
# Time simulation: run length [s], moment pulse length [ms], CVODE tolerances and the
# CVODE step limit per output interval.
SIM_T_END_S = 10.0
PULSE_MS = 10.0
SIM_RTOL = 1e-8
SIM_ATOL = 1e-10
SIM_MAX_STEPS = 100000
# Largest point count of one scan or grid (sweep points, q-sweep points, altitudes of an
# envelope, frequencies of a mu sweep), largest number of runs of one LCO simulation sweep
# (q points × freeplays) and of worker processes: larger requests are refused before any
# computing, since they would run for hours or exhaust memory.
MAX_SCAN_POINTS = 100_000
MAX_SIM_RUNS = 1000
MAX_JOBS = 64
# Largest recorded history of one simulation [bytes]: (t_end × output rate + 1) samples ×
# the recorded signals × 8 B, held twice (the engine's record and its Python copy). A
# longer run is refused before it starts instead of exhausting memory minutes in.
SIM_MAX_RECORD_BYTES = 2 * 1024**3
# Largest estimated memory of a campaign's results table (rows = samples × flight points;
# asecli.campaign.run.table_bytes) [bytes]: a larger campaign is refused before it starts.
CAMPAIGN_MAX_TABLE_BYTES = 4 * 1024**3
# A simulation has diverged when its fin pitch travel |α| exceeds this [deg] (far past
# any fin's mechanical stops and the small-angle aerodynamics) or its oscillation grows;
# its step metrics (overshoot, settling) are then reported as null, not as huge numbers.
SIM_DIVERGED_PITCH_DEG = 30.0
# A describing-function branch whose frequency is below this [Hz] is a static
# (divergence-like) equilibrium change, not an oscillation (LCO).
LCO_STATIC_FREQUENCY_HZ = 1e-3
# Flutter clearance (MIL-A-8870C 3.1.1): no flutter up to 1.15 × the limit speed (15 % in
# equivalent airspeed), i.e. 1.32 × the limit dynamic pressure at fixed airspeed, and a
# structural damping coefficient g = 2ζ of at least 0.03 for every mode up to the limit.
CLEARANCE_MARGIN_SPEED = 1.15
CLEARANCE_MARGIN_Q = 1.32
CLEARANCE_G_REQUIRED = 0.03
