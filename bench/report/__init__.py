"""Report rendering: summary tables, the claims ledger, figures and the Markdown document."""

from .render import render

__all__ = ["render"]
