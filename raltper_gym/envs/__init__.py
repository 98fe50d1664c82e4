"""One environment per module; ids are registered in :mod:`raltper_gym`."""
