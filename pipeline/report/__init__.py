"""The validation report: ``runs/report/index.html`` (self-contained) and ``report.md``."""

from .build import write_report

__all__ = ["write_report"]
