"""screwgrasp: task-oriented grasp planning as a service (the distribution's top layer: the CLI)."""

__version__ = "0.1.0"
