"""Tracking evaluation: metrics, baselines, tables."""
