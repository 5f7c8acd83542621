"""The name of the shipped model the planner loads by default (no torch import: the CLI's options use it)."""

#: The model the planner uses by default: v2 fine-tuned on every family, thin boxes included (docs/network.md).
DEFAULT_MODEL = "v3"
