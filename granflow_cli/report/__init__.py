"""The reproduction report: the paper's claims recomputed, and the Markdown builder.

:mod:`.claims` computes every number of the claims table from the model; :mod:`.build`
runs the figure configs through the sweep machinery, draws the figures, runs the
benchmark and writes ``docs/report.md``.  The physics never imports this package.
"""
