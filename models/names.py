"""The name of the shipped model the planner loads by default (no torch import: the CLI's options use it)."""

#: The model the planner uses by default: trained on every screw family; v3 is shipped beside it (docs/network.md).
DEFAULT_MODEL = "v2"
