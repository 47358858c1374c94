"""Presentation: Matplotlib figures (Agg), Markdown/HTML reports."""
