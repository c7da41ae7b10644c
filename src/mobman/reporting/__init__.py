"""Figures, tables and the reproduction report (everything a person reads)."""
