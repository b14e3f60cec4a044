"""Figures and animations: the only modules that import matplotlib
(``plots``: fitness curves, Fig. 2a, scalability, Fig. 2b, detachments, run
comparisons; ``render``: one recorded trial as PNG and GIF)."""
