"""The offline FGE worker (DESIGN.md sections 6 and 7).

Trial files, batch runs on Dask, reports, and the service's evaluation queue.

Layer: above the planner (it calls :func:`service.planner.fge.fge_trial`), beside the HTTP and
gRPC servers; nothing below imports it.
"""
