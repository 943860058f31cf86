"""Sensor and module faults the sim station injects (issue 14; DESIGN.md "Faults")."""
