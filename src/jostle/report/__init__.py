"""The ``jostle reproduce`` report: thesis results recomputed, compared and rendered."""

from jostle.report.framework import Check, Claim, ReportContext, Section

__all__ = ["Check", "Claim", "ReportContext", "Section"]
