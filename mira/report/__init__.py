"""The HTML report of an analysed campaign: one self-contained page (`mira report`).

It sits above the analysis and campaign layers (it renders their results) and below the
workspace and CLI, which gather the inputs; nothing in analysis or campaign imports it.
"""

from mira.report.html import render_report
from mira.report.model import ReportInputs

__all__ = ["ReportInputs", "render_report"]
