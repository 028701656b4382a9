"""Robot interfaces: the robot side of an env (plant, actions, observations, the robot's own signals)."""
