"""The planner core and the service layer of screwgrasp (HTTP + gRPC arrive with their issues).

Wire schemas live in :mod:`service.schemas`, separate from the domain types of
:mod:`screwmetric`; :mod:`service.convert` is the one place that maps between them.
"""
