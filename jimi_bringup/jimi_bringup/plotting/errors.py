"""Errors of the plotting package (bag series, dashboard, CSV); all are user-facing CliErrors.

``NotABagError`` is the CLI's own (``jimi_bringup.cli.errors``), re-exported here so that the
plotting code and its callers catch one class whoever opened the bag.
"""

from __future__ import annotations

from jimi_bringup.cli.errors import CliError, NotABagError

__all__ = [
    'CsvFormatError',
    'NotABagError',
    'NothingToPlotError',
    'PlotError',
    'UnknownSeriesError',
]


class PlotError(CliError):
    """A plotting request that cannot be fulfilled (printed as ``jimi plot: error: ...``)."""


class UnknownSeriesError(PlotError):
    """A ``topic/field`` selector names a missing topic, or a field absent or not numeric."""


class NothingToPlotError(PlotError):
    """No series selected, or every selected series is empty."""


class CsvFormatError(PlotError):
    """A CSV file that is not in the layout ``write_csv`` produces."""
