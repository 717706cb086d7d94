"""Paper reproductions by simulation: each returns a frozen result with the numbers printed.

- :func:`laribi_table1`: Laribi 2017 Table 1, mean height errors of the multipath height finder.

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from .laribi2017 import LARIBI_TABLE1, Table1Result, laribi_scenario, laribi_table1

__all__ = ["LARIBI_TABLE1", "Table1Result", "laribi_scenario", "laribi_table1"]
