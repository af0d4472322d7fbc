"""Fault detection and isolation: residual bank, sequential tests, isolation (issue 13).

A core layer: it never imports the CLI, the reports or the plots. See docs/diagnosis.md.
"""

from ohmdrive.diagnosis.monitor import DiagnosisConfig, DiagnosisReport, Plant, diagnose

__all__ = ["DiagnosisConfig", "DiagnosisReport", "Plant", "diagnose"]
