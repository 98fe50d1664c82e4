"""The environments, one per module; ids are registered in :mod:`raltper_gym`.

``common`` (what every env shares), ``observation`` (the one observation contract: keys and
spaces), ``base`` (the differential-drive base: ``lane``, ``open_area``) and ``highway_base``
(the highway-env wrapper base: ``highway``, ``parking``).
"""
