"""Outputs that read `SimulationResult`: figures, reports, metric files."""
