"""Figures: airport graphs, routes and reference trajectories (matplotlib, Agg backend)."""
