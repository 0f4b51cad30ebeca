"""A polyfem plug-in: the problem type ``reaction`` and the element family ``p1_copy``."""
