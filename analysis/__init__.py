"""analysis: the paper's claims checked, and the report that shows the evidence.

Built on :mod:`quadload` (the system) with python-control, cvxpy and matplotlib.
"""
