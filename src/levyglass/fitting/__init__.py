"""Fitting: power-law fits with honest errors and scaling collapses (paper §IV-V)."""
