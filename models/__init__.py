"""The metric network, its training data and training (issue #3).

Layer: imports :mod:`screwmetric` (geometry, SOCP labels); imported by :mod:`service`.
"""
