"""model_spawner: the bottle model and the spawner that puts bottles on the belt (sim side)."""
