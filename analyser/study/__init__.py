"""Design studies: a grid of geometries of one robot file, each design analysed in its own process.

>>> table = sweep("rpr3", {"b1b2": [16.0, 17.04, 18.0]}, "out/study", options="fast")
>>> table.rows[0]["uniqueness_domains"]
"""

from .grid import Design, make_grid, parse_param
from .sweep import load_table, sweep
from .table import SweepTable, count_columns, design_row

__all__ = ["sweep", "load_table", "SweepTable", "design_row", "count_columns", "make_grid", "parse_param", "Design"]
