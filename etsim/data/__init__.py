"""EvD-style dataset: sequence selection, files on disk, generation, torch streams."""
