"""The in-process planner: region, ranked poses, certificates and single-trial FGE."""

from screwmetric.geometry.pivot import EnvContact
from service.planner.pipeline import network_scorer, plan
from service.planner.types import PlanOptions, PlanResult

__all__ = ["EnvContact", "PlanOptions", "PlanResult", "network_scorer", "plan"]
