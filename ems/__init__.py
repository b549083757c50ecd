"""Energy management: everything that decides the split between the engine and the battery."""
