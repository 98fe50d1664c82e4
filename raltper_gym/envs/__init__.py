"""The environments, one per module; ids are registered in :mod:`raltper_gym`.

``common`` (what every env shares), ``observation`` (the one observation contract: keys and
spaces), ``base`` (the differential-drive base), ``lane_base`` (the lane: ``lane`` and the
stress envs ``lane_crowd``, ``crossing``, ``lane_erratic``), ``open_area_base`` (the 12 m
area: ``open_area`` and the stress env ``open_area_dynamic``) and ``highway_base`` (the
highway-env wrapper base: ``highway``, ``parking``).
"""
