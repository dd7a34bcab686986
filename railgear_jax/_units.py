"""Unit factors at the package's edges (SI inside; mm and km/h in the CLI, files and plots)."""

KMH = 1.0 / 3.6
"""m/s in one km/h: ``speed_m_s = speed_kmh * KMH``, ``speed_kmh = speed_m_s / KMH``."""

MM = 1e-3
"""m in one mm: ``length_m = length_mm * MM``, ``length_mm = length_m / MM``."""
