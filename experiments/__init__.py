"""Command lines: run, sweep, plot, radio (radio alone) and bench. Nothing imports this package."""
