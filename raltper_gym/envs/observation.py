"""Placeholder for the observation contract (replaced by the world refactor)."""

EGO = "ego"
GOAL = "goal"
OBSTACLES = "obstacles"
OBSTACLES_MASK = "obstacles_mask"
OBSTACLES_HEADING = "obstacles_heading"
OBSTACLES_SIZE = "obstacles_size"
OBSTACLES_SPEED = "obstacles_speed"
OBSTACLES_ID = "obstacles_id"
BASE_KEYS = (EGO, GOAL, OBSTACLES, OBSTACLES_MASK)
VEHICLE_KEYS = (OBSTACLES_HEADING, OBSTACLES_SIZE, OBSTACLES_SPEED, OBSTACLES_ID)
