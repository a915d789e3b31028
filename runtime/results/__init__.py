"""A run's results: its metrics, figures and animations, and the folder they are written to."""
