"""The learned prior (seed §4–5): Polygons Transformer and PPO. Not built yet (issue 4)."""
