"""Paper reproductions by simulation: each returns a frozen result with the numbers printed.

- :func:`laribi_table1`: 001 Table 1, mean height errors of the multipath height finder.
"""

from .laribi2017 import LARIBI_TABLE1, Table1Result, laribi_scenario, laribi_table1

__all__ = ["LARIBI_TABLE1", "Table1Result", "laribi_scenario", "laribi_table1"]
