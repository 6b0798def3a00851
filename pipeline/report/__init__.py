"""The validation report: ``runs/report/index.html`` (self-contained) and ``report.md``.
``write_report`` is imported on first use, so that importing :mod:`pipeline.report.plots`
(the figure worker of ``pipeline run``) does not import the page builder."""

__all__ = ["write_report"]


def __getattr__(name: str):
    if name == "write_report":
        from .build import write_report

        return write_report
    raise AttributeError(name)
