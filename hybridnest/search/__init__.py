"""The search driver: population search over layouts with proposals, elites and workers."""
