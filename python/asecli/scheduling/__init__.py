"""Gain-scheduled H∞ along a flight line (docs/scheduling.md): designs at several dynamic
pressures, a common realisation interpolated in q, and its verification against the
case's single robust design."""
