"""From flight logs to learning data: the five-point stencil, the residual-force labels and
network inputs (paper eqs. 1, 10, 11), sub-datasets and the dataset file format.
"""
